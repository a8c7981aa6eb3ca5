# The vibring explorer. Build: docker build -t vibring .   Run: docker run -p 5006:5006 vibring
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    VIBRING_PORT=5006 \
    VIBRING_ALLOWED_ORIGIN=localhost:5006

WORKDIR /opt/vibring
COPY pyproject.toml README.md ./
COPY vibring_core ./vibring_core
COPY app ./app
RUN pip install . && useradd --create-home --uid 10001 vibring

USER vibring
EXPOSE 5006

HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
    CMD ["python", "-c", "import os, urllib.request; urllib.request.urlopen('http://127.0.0.1:%s/liveness' % os.environ.get('VIBRING_PORT', '5006'), timeout=4)"]

# Exec form. The allowed websocket origin(s) come from $VIBRING_ALLOWED_ORIGIN (comma-separated
# HOST[:PORT]), which `vibring serve` reads when --allow-websocket-origin is not given:
#   docker run -p 8080:5006 -e VIBRING_ALLOWED_ORIGIN=myhost:8080 vibring
CMD ["vibring", "serve", "--address", "0.0.0.0", "--port", "5006", "--num-procs", "1"]
