# Mirrors the README: Python 3.11, the pinned requirements, then the main command.
FROM python:3.11-slim
WORKDIR /app
COPY requirements.txt .
RUN python -m pip install --no-cache-dir -r requirements.txt
COPY core ./core
COPY app ./app
COPY assets ./assets
COPY examples ./examples
# The Streamlit app arrives with issue 5; until then the container runs the reachability check.
EXPOSE 8501
CMD ["python", "-m", "core", "solve", "grid-2", "--time-limit", "60", "--out", "/tmp/result"]
