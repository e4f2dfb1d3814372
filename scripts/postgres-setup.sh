#!/usr/bin/env bash
# Make sure a PostgreSQL server answers on 127.0.0.1:5432 and that the role and
# database of the test suite exist. Idempotent; run as root (CI) or as a user
# who may connect as the postgres superuser.
set -euo pipefail

ROLE=${PG_ROLE:-calibration}
DB=${PG_DATABASE:-calibration}

if ! command -v pg_isready >/dev/null 2>&1; then
  echo "Installing PostgreSQL from Debian's packages"
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql >/dev/null
fi
if ! pg_isready -q -h 127.0.0.1 -p 5432; then
  version=$(ls /etc/postgresql | sort -V | tail -n 1)
  echo "Starting PostgreSQL $version"
  pg_ctlcluster --skip-systemctl-redirect "$version" main start || true
fi
for _ in $(seq 1 30); do
  pg_isready -q -h 127.0.0.1 -p 5432 && break
  sleep 1
done
pg_isready -h 127.0.0.1 -p 5432

psql_super() {
  if psql -h 127.0.0.1 -U postgres -d postgres -tAc 'select 1' >/dev/null 2>&1; then
    psql -h 127.0.0.1 -U postgres -d postgres -v ON_ERROR_STOP=1 -tA "$@"
  else
    runuser -u postgres -- psql -d postgres -v ON_ERROR_STOP=1 -tA "$@"
  fi
}

psql_super -c "DO \$\$ BEGIN
  IF NOT EXISTS (SELECT FROM pg_roles WHERE rolname = '$ROLE') THEN
    CREATE ROLE $ROLE LOGIN CREATEDB PASSWORD '$ROLE';
  END IF;
END \$\$;" >/dev/null
# The application's role of the production recipe (scripts/postgres-app-role.sql), for the test that
# connects as it and finds the audit log closed to it.
APP_ROLE=${PG_APP_ROLE:-calibration_app}
psql_super -c "DO \$\$ BEGIN
  IF NOT EXISTS (SELECT FROM pg_roles WHERE rolname = '$APP_ROLE') THEN
    CREATE ROLE $APP_ROLE LOGIN PASSWORD '$APP_ROLE';
  END IF;
END \$\$;" >/dev/null
if [ -z "$(psql_super -c "SELECT 1 FROM pg_database WHERE datname = '$DB'")" ]; then
  psql_super -c "CREATE DATABASE $DB OWNER $ROLE" >/dev/null
fi
echo "PostgreSQL ready: postgres://$ROLE:$ROLE@127.0.0.1:5432/$DB"
