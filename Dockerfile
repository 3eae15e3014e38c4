# The retamp image of docker-compose.yml: the package and its pinned dependencies on Python 3.11.
FROM python:3.11-slim
RUN apt-get update -qq \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends libegl1 libgl1 libosmesa6 \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /app
COPY pyproject.toml README.md alembic.ini ./
COPY retamp retamp
COPY schemas schemas
COPY services services
COPY api api
COPY workers workers
COPY migrations migrations
RUN pip install --no-cache-dir -e .
ENV RETAMP_DATA=/data
VOLUME /data
EXPOSE 8000
CMD ["retamp", "serve", "--host", "0.0.0.0", "--port", "8000", "--workers", "0"]
