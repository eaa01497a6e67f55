# COLMAS Studio image: build from the repository root with
#   docker build -f docker/Dockerfile -t colmas .
# Run it behind the authenticating proxy of docker/compose.yaml (see docker/README.md): the editor
# itself has no authentication, so this image never publishes it directly.

# ---- build stage: wheels for colmas and every dependency (compilers stay here) ----
FROM python:3.11-slim AS build
WORKDIR /src
COPY pyproject.toml README.md ./
COPY colmas_app ./colmas_app
RUN pip wheel --no-cache-dir --wheel-dir /wheels ".[sweep]"

# ---- runtime stage: the wheels only, a non-root user, data on a volume ----
FROM python:3.11-slim
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 COLMAS_HEALTH_URL=http://127.0.0.1:8080/
RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin colmas \
 && mkdir -p /data && chown colmas:colmas /data
COPY --from=build /wheels /wheels
RUN pip install --no-cache-dir --no-index --find-links /wheels "colmas[sweep]" && rm -rf /wheels
COPY --chown=root:root docker/healthcheck.py /usr/local/bin/colmas-healthcheck
COPY --chown=root:root scenarios /opt/colmas/scenarios
USER colmas
WORKDIR /data
VOLUME ["/data"]
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
  CMD ["python", "/usr/local/bin/colmas-healthcheck"]
# 0.0.0.0 inside the container only: the compose file keeps this port on its internal network.
CMD ["colmas", "serve", "--host", "0.0.0.0", "--port", "8080"]
