#!/usr/bin/env bash
# Start the servers the tests talk to when they are not running: PostgreSQL (127.0.0.1:5432, database
# `test`) and Redis (127.0.0.1:6379). Waits until each answers; fails if one cannot be started.
set -euo pipefail

wait_for() {  # name, command
  for _ in $(seq 60); do eval "$2" >/dev/null 2>&1 && return 0; sleep 1; done
  echo "$1 did not come up" >&2
  return 1
}

if ! pg_isready -h 127.0.0.1 -p 5432 -q 2>/dev/null; then
  echo "starting PostgreSQL"
  if command -v pg_ctlcluster >/dev/null && ls /etc/postgresql/*/main >/dev/null 2>&1; then
    version=$(ls /etc/postgresql | sort -V | tail -1)
    pg_ctlcluster "$version" main start || service postgresql start
  else
    service postgresql start
  fi
  wait_for PostgreSQL "pg_isready -h 127.0.0.1 -p 5432 -q"
fi
psql -h 127.0.0.1 -U postgres -lqt 2>/dev/null | cut -d'|' -f1 | grep -qw test \
  || createdb -h 127.0.0.1 -U postgres test 2>/dev/null || true

if ! redis-cli -h 127.0.0.1 -p 6379 ping 2>/dev/null | grep -q PONG; then
  echo "starting Redis"
  redis-server --bind 127.0.0.1 --port 6379 --daemonize yes --save "" --appendonly no
  wait_for Redis "redis-cli -h 127.0.0.1 -p 6379 ping | grep -q PONG"
fi
