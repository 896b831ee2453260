# Mirrors the README: Python 3.11, the pinned requirements, then the main command.
FROM python:3.11-slim
WORKDIR /app
# Debian's chromium: plotly's PNG export (kaleido) drives it headless
RUN apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends chromium \
    && rm -rf /var/lib/apt/lists/*
COPY requirements.txt requirements-notebooks.txt ./
RUN python -m pip install --no-cache-dir -r requirements.txt -r requirements-notebooks.txt
COPY core ./core
COPY app ./app
COPY assets ./assets
COPY examples ./examples
# the notebooks import core and app from anywhere; their .ipynb twins made once here
ENV PYTHONPATH=/app
RUN jupytext --quiet --sync examples/notebooks/[0-9]*.py
# The web app, as `bash scripts/run.sh` starts it:  docker run -p 8501:8501 IMAGE
# The notebooks in JupyterLab:  docker run -p 8888:8888 IMAGE jupyter lab --ip 0.0.0.0 --allow-root \
#     --no-browser --notebook-dir examples/notebooks     (open the printed URL with its token)
# The solver:  docker run IMAGE python -m core solve grid-2 --out /tmp/result
EXPOSE 8501 8888
CMD ["python", "-m", "streamlit", "run", "app/main.py", "--server.port", "8501", "--server.address", "0.0.0.0", \
     "--server.headless", "true", "--browser.gatherUsageStats", "false"]
