# ShockLab service image: the Python package with its compiled engine and the built dashboard.
FROM node:20-bookworm-slim AS frontend
WORKDIR /src/frontend
COPY frontend/ ./
RUN if [ -f package.json ]; then npm ci && npm run build; else mkdir -p dist; fi

FROM python:3.11-slim-bookworm
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 SHOCKLAB_DATA_DIR=/data \
    NUMBA_CACHE_DIR=/app/numba-cache
WORKDIR /app
COPY pyproject.toml README.md ./
COPY backend/ backend/
COPY models/ models/
COPY migrations/ migrations/
COPY alembic.ini ./
COPY --from=frontend /src/frontend/dist/ frontend/dist/
# The analysis compiled into numba's cache at build time: a container starts warm. Then a
# user without privileges who owns only the data directory.
RUN pip install --no-cache-dir . \
    && shocklab warm-up \
    && useradd --system --uid 10001 --no-create-home shocklab \
    && mkdir -p /data && chown shocklab /data && chmod 0700 /data \
    && chmod -R a+rX /app/numba-cache
USER shocklab
VOLUME /data
EXPOSE 8000
HEALTHCHECK --interval=15s --timeout=3s --retries=5 \
    CMD python -c "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz').status != 200)"
CMD ["sh", "-c", "shocklab db upgrade && shocklab serve --host 0.0.0.0 --port 8000"]
