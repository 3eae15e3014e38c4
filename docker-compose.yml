# retamp in production: the API, N workers (docker compose up --scale worker=N), one trainer, Redis as the
# broker and PostgreSQL as the index. The Parquet files live in the shared `data` volume (on several
# machines: a shared filesystem mounted at /data). Set RETAMP_API_TOKEN before `docker compose up`.
x-retamp: &retamp
  build: .
  image: retamp:latest
  environment: &env
    RETAMP_ENVIRONMENT: production
    RETAMP_API_TOKEN: ${RETAMP_API_TOKEN:?set RETAMP_API_TOKEN to a secret}
    RETAMP_DATA: /data
    RETAMP_DATABASE_URL: postgresql+psycopg://retamp:retamp@postgres:5432/retamp
    RETAMP_BROKER_URL: redis://redis:6379/0
  volumes:
    - data:/data
  restart: unless-stopped

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: retamp
      POSTGRES_PASSWORD: retamp
      POSTGRES_DB: retamp
    volumes:
      - postgres:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U retamp -d retamp"]
      interval: 5s
      timeout: 5s
      retries: 20
    restart: unless-stopped

  redis:
    image: redis:7
    command: ["redis-server", "--appendonly", "yes"]
    volumes:
      - redis:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 5s
      retries: 20
    restart: unless-stopped

  prestart:
    <<: *retamp
    command: ["alembic", "upgrade", "head"]
    restart: "no"
    depends_on:
      postgres:
        condition: service_healthy

  api:
    <<: *retamp
    command: ["retamp", "serve", "--host", "0.0.0.0", "--port", "8000", "--workers", "0"]
    ports:
      - "8000:8000"
    depends_on: &ready
      prestart:
        condition: service_completed_successfully
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=5)"]
      interval: 10s
      timeout: 10s
      retries: 10

  worker:
    <<: *retamp
    command: ["retamp", "worker", "--queues", "jobs", "--concurrency", "2"]
    depends_on: *ready
    healthcheck: &worker_health
      test: ["CMD", "python", "-c", "import sys; from workers.app import create_celery; sys.exit(0 if create_celery().control.ping(timeout=5) else 1)"]
      interval: 30s
      timeout: 15s
      retries: 5
    stop_grace_period: 60s

  trainer:
    <<: *retamp
    command: ["retamp", "worker", "--queues", "training", "--concurrency", "1"]
    depends_on: *ready
    healthcheck: *worker_health
    stop_grace_period: 60s

volumes:
  data:
  postgres:
  redis:
