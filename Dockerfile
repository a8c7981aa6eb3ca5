# The vibring explorer. Build: docker build -t vibring .   Run: docker run -p 5006:5006 vibring
# The base image is pinned by digest (python:3.11-slim, the image index); to move it, pass
# another: docker build --build-arg BASE_IMAGE=python:3.11-slim@sha256:<digest> -t vibring .
ARG BASE_IMAGE=python:3.11-slim@sha256:9c900dea9e8fb7e16277c179b555cc72d29a352dbc33cff48ad5a0412fd5bfc7
FROM ${BASE_IMAGE}

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    VIBRING_PORT=5006 \
    VIBRING_ALLOWED_ORIGIN=localhost:5006

WORKDIR /opt/vibring
COPY pyproject.toml README.md ./
COPY .ci/constraints.txt ./constraints.txt
COPY vibring_core ./vibring_core
COPY app ./app
# jemalloc: `vibring serve` runs on it (memory handed back after sessions close; app/cli/serving.py).
RUN apt-get update && apt-get install -y --no-install-recommends libjemalloc2 \
    && rm -rf /var/lib/apt/lists/*
# The exact tested set of dependencies (the lock file), not whatever pip resolves today.
RUN pip install -c constraints.txt . && useradd --create-home --uid 10001 vibring

USER vibring
EXPOSE 5006

# Probes the port the server listens on: both read $VIBRING_PORT.
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
    CMD ["python", "-c", "import os, urllib.request; urllib.request.urlopen('http://127.0.0.1:%s/liveness' % os.environ.get('VIBRING_PORT', '5006'), timeout=4)"]

# Exec form. The port comes from $VIBRING_PORT and the allowed websocket origin(s) from
# $VIBRING_ALLOWED_ORIGIN (comma-separated HOST[:PORT]):
#   docker run -p 8080:8080 -e VIBRING_PORT=8080 -e VIBRING_ALLOWED_ORIGIN=myhost:8080 vibring
CMD ["vibring", "serve", "--address", "0.0.0.0", "--num-procs", "1"]
