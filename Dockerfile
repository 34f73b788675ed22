# hexapod-cpg control server with the PyBullet simulator (docs/api.md, "Docker").
# Build and run with docker compose (see docker-compose.yml); the server binds 0.0.0.0 in
# the container, so it needs a token: HEXAPOD_TOKEN.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_DISABLE_PIP_VERSION_CHECK=1

# A compiler for any dependency without a wheel for this platform (pybullet on some arches).
RUN apt-get update \
    && apt-get install -y --no-install-recommends build-essential \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /app
COPY pyproject.toml README.md ./
COPY controller ./controller
COPY server ./server
COPY urdf ./urdf
COPY web ./web
COPY examples ./examples
# Editable: the server finds urdf/ and web/ beside its package.
RUN pip install --no-cache-dir -e .

# Serial access for the real robot needs the dialout group.
RUN useradd --create-home --groups dialout hexapod && mkdir /data && chown hexapod /data
USER hexapod
VOLUME /data

EXPOSE 8000 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s \
    CMD python -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4)"
ENTRYPOINT ["hexapod-cpg"]
CMD ["serve", "--host", "0.0.0.0", "--viser-host", "0.0.0.0", "--data-dir", "/data"]
