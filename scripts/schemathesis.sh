#!/usr/bin/env bash
# The OpenAPI schema is the contract: schemathesis (all checks, every operation, its stateful
# phase) against a server of a scratch demo lab, authenticated as the demo technician.
# Run by .ci/run; `make schemathesis` by hand. Exit status: schemathesis's.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
ST=.venv-schemathesis/bin/schemathesis
PORT=${SCHEMATHESIS_PORT:-8766}
EXAMPLES=${SCHEMATHESIS_EXAMPLES:-20}
scratch=$(mktemp -d)
export DATABASE_URL="sqlite:///$scratch/lab.sqlite3" MEDIA_ROOT="$scratch/media" DJANGO_DEBUG=0 \
       DJANGO_SECRET_KEY="schemathesis-only-$(date +%s)-0123456789abcdefghijklmnop" VERIFY_RATE_PER_MINUTE=100000 \
       AXES_FAILURE_LIMIT=100000 AXES_USERNAME_FAILURE_LIMIT=100000
test -x "$ST" || { python3 -m venv .venv-schemathesis && .venv-schemathesis/bin/pip install --quiet -r requirements-schemathesis.txt; }
$PY manage.py migrate -v0
$PY manage.py load_demo >/dev/null
$PY manage.py runserver "127.0.0.1:$PORT" --noreload >"$scratch/server.log" 2>&1 &
server=$!
trap 'kill $server 2>/dev/null; rm -rf "$scratch"' EXIT
for _ in $(seq 50); do curl -sf "http://127.0.0.1:$PORT/healthz" >/dev/null && break; sleep 0.2; done
token_of() {
  curl -sf -X POST -d username="$1" -d password=calibrate "http://127.0.0.1:$PORT/api/v1/token/" \
    | $PY -c 'import json, sys; print(json.load(sys.stdin)["token"])'
}
tech=$(token_of tech)
curl -sf -H "Authorization: Token $tech" "http://127.0.0.1:$PORT/api/schema/?format=json" -o "$scratch/schema.json"
# As the technician (every operation) and as the demo customer (the certificates; the rest answers 403).
# DELETE /api/v1/token/ would revoke the token the run authenticates with: it has its own test.
for user in tech customer; do
  echo "schemathesis as $user"
  "$ST" --config-file schemathesis.toml --no-color run "$scratch/schema.json" --url "http://127.0.0.1:$PORT" \
      -H "Authorization: Token $(token_of "$user")" --checks all --max-examples "$EXAMPLES" --workers 1 \
      --exclude-method DELETE --seed 1956
done
