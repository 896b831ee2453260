# Mirrors the README: Python 3.11, the pinned requirements, then the main command.
FROM python:3.11-slim
WORKDIR /app
# Debian's chromium: plotly's PNG export (kaleido) drives it headless
RUN apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends chromium \
    && rm -rf /var/lib/apt/lists/*
COPY requirements.txt .
RUN python -m pip install --no-cache-dir -r requirements.txt
COPY core ./core
COPY app ./app
COPY assets ./assets
COPY examples ./examples
# The Streamlit app arrives with issue 5; until then the container runs the search on grid-2.
EXPOSE 8501
CMD ["python", "-m", "core", "solve", "grid-2", "--time-limit", "60", "--out", "/tmp/result"]
