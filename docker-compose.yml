# ShockLab with PostgreSQL: the database, a one-shot schema upgrade, the app replicas behind
# a proxy and the job workers. Scale either with `--scale` (docs/operations.md, "Scaling out"):
#   SHOCKLAB_SECRET_KEY=$(python -c 'import secrets; print(secrets.token_urlsafe(48))') \
#     docker compose up -d --scale app=2 --scale worker=4
x-shocklab-env: &shocklab-env
  SHOCKLAB_DATABASE_URL: postgresql+psycopg://shocklab:shocklab@db:5432/shocklab
  SHOCKLAB_DATA_DIR: /data
  # One key for every replica (a token from one is good on all); compose refuses to start
  # without it rather than let each replica sign with a key of its own.
  SHOCKLAB_SECRET_KEY: ${SHOCKLAB_SECRET_KEY:?set SHOCKLAB_SECRET_KEY (at least 32 bytes)}

services:
  db:
    image: postgres:15
    environment:
      POSTGRES_USER: shocklab
      POSTGRES_PASSWORD: shocklab
      POSTGRES_DB: shocklab
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "shocklab", "-d", "shocklab"]
      interval: 5s
      timeout: 3s
      retries: 20

  migrate:
    build: .
    command: ["shocklab", "db", "upgrade"]
    environment: *shocklab-env
    volumes:
      - appdata:/data
    depends_on:
      db:
        condition: service_healthy

  app:
    build: .
    command: ["shocklab", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      <<: *shocklab-env
      SHOCKLAB_MIGRATE_ON_START: "false"  # the migrate service did it, once
      SHOCKLAB_WORKER_THREADS: "0"  # jobs run in the worker service, which scales on its own
      SHOCKLAB_RIG_PORT: "0"  # the live rig is one process's state: run it on one host only
      # Only the proxy reaches the app (no published port): trust its X-Forwarded-For, so
      # the sign-in throttle sees the clients' addresses.
      FORWARDED_ALLOW_IPS: "*"
    volumes:
      - appdata:/data
    depends_on:
      migrate:
        condition: service_completed_successfully
    restart: unless-stopped
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/readyz').status != 200)"]
      interval: 10s
      timeout: 3s
      retries: 10

  proxy:
    image: nginx:1.27
    volumes:
      - ./deploy/nginx.conf:/etc/nginx/conf.d/default.conf:ro
    ports:
      - "127.0.0.1:8000:8000"
    depends_on:
      app:
        condition: service_healthy
    restart: unless-stopped
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8000/healthz"]
      interval: 10s
      timeout: 3s
      retries: 10

  worker:
    build: .
    command: ["shocklab", "worker", "--threads", "1"]
    environment: *shocklab-env
    volumes:
      - appdata:/data
    depends_on:
      migrate:
        condition: service_completed_successfully
    # A killed worker comes back under its own host name and queues again the jobs it was
    # running (sibling workers on the same host do that within seconds, see docs/jobs.md).
    restart: unless-stopped
    # About 1 core each: one job at a time, its compiled kernels on one thread (numba/scipy).
    cpus: 1.0

volumes:
  pgdata:
  appdata:
