# ShockLab with PostgreSQL: the app (migrates at start), a job worker and the database.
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

  app:
    build: .
    command: ["sh", "-c", "shocklab db upgrade && shocklab serve --host 0.0.0.0 --port 8000"]
    environment:
      SHOCKLAB_DATABASE_URL: postgresql+psycopg://shocklab:shocklab@db:5432/shocklab
      SHOCKLAB_DATA_DIR: /data
    volumes:
      - appdata:/data
    ports:
      - "127.0.0.1:8000:8000"
    depends_on:
      db:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/readyz').status != 200)"]
      interval: 10s
      timeout: 3s
      retries: 10

  worker:
    build: .
    command: ["shocklab", "worker"]
    environment:
      SHOCKLAB_DATABASE_URL: postgresql+psycopg://shocklab:shocklab@db:5432/shocklab
      SHOCKLAB_DATA_DIR: /data
    volumes:
      - appdata:/data
    depends_on:
      app:
        condition: service_healthy

volumes:
  pgdata:
  appdata:
