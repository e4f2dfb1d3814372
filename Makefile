# The two commands of the README:
#   make run   set up .venv, migrate the SQLite database, load the demo lab, serve on 127.0.0.1:8000
#   make test  set up .venv and what the tests need, run the whole suite
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
ADDR ?= 127.0.0.1:8000
# Python keeps its compiled modules (__pycache__, ignored by git) even where the environment says not to:
# every test worker, server and command in a subprocess otherwise compiles the project and the tests anew
# (pytest's assertion rewriting alone is 3 s a process).
unexport PYTHONDONTWRITEBYTECODE

.PHONY: schemathesis run serve test test-postgres install install-test system-deps lint mutate bench bench-load bench-faults bench-smoke backup restore clean

# Debian packages the tests need: Chromium for the browser tests (Playwright
# drives it; it never downloads a browser of its own), poppler-utils for
# reading PDFs (pdftotext, pdftoppm), HarfBuzz subsetting for WeasyPrint.
APT_PACKAGES := chromium poppler-utils libharfbuzz-subset0 curl
# another apt (a second checkout setting up, the system's own updates) holds dpkg's lock: wait for it
APT_WAIT := -o DPkg::Lock::Timeout=600
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

$(VENV)/.installed: requirements.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt
	touch $@

$(VENV)/.installed-test: $(VENV)/.installed requirements-test.txt
	$(PY) -m pip install --quiet -r requirements-test.txt
	touch $@

install: $(VENV)/.installed

install-test: $(VENV)/.installed-test

# The demo's signing key and timestamp authority: a demo CA, signer and TSA made once in var/signing
# (manage.py demo_signer), unless the environment names a key and a TSA of its own (README, Signing key);
# a TSA_URL is used before the demo's TSA. The demo CA's CRL goes with the demo signer only (a key of the
# environment's own fetches the CRLs its certificates name, unless SIGNING_CRL_FILE names them).
DEMO_SIGNING := SIGNING_CRL_FILE=$${SIGNING_CRL_FILE:-$$(test -n "$$SIGNING_KEY_FILE$$SIGNING_PKCS12_FILE" || \
  echo var/signing/root.crl)} SIGNING_KEY_FILE=$${SIGNING_KEY_FILE:-var/signing/signer.key} \
  SIGNING_CERT_FILE=$${SIGNING_CERT_FILE:-var/signing/signer.pem} SIGNING_CHAIN_FILE=$${SIGNING_CHAIN_FILE:-var/signing/chain.pem} \
  TSA_KEY_FILE=$${TSA_KEY_FILE:-var/signing/tsa.key} TSA_CERT_FILE=$${TSA_CERT_FILE:-var/signing/tsa.pem} \
  TSA_CHAIN_FILE=$${TSA_CHAIN_FILE:-var/signing/tsa-root.pem}
run: install
	$(PY) manage.py migrate --no-input
	@test -n "$$SIGNING_KEY_FILE$$SIGNING_PKCS12_FILE" -a -n "$$TSA_URL$$TSA_KEY_FILE" || \
	  $(PY) manage.py demo_signer var/signing
	$(DEMO_SIGNING) SITE_URL=$${SITE_URL:-http://$(ADDR)} $(PY) manage.py load_demo
	@echo "Serving the demo lab on http://$(ADDR)/"
	$(DEMO_SIGNING) SITE_URL=$${SITE_URL:-http://$(ADDR)} $(PY) manage.py runserver $(ADDR)

system-deps:
	@missing=""; for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "Installing Debian packages:$$missing"; \
	  $(SUDO) apt-get $(APT_WAIT) update -qq && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get $(APT_WAIT) install -y -qq $$missing >/dev/null; \
	fi

# The production configuration: gunicorn on $(BIND) with $(WEB_CONCURRENCY) workers,
# settings from the environment (README, "Production"); migrate before the first serve.
BIND ?= 127.0.0.1:8000
WEB_CONCURRENCY ?= 4
serve: install
	@test -n "$$DJANGO_SECRET_KEY" || (echo "DJANGO_SECRET_KEY is not set (see README, Production)" && exit 2)
	@test -n "$$AUDIT_KEYS" || (echo "AUDIT_KEYS is not set (see README, Production)" && exit 2)
	@test -n "$$SITE_URL" || (echo "SITE_URL is not set (see README, Production)" && exit 2)
	DJANGO_SETTINGS_MODULE=config.settings.production $(PY) manage.py collectstatic --no-input -v 0
	DJANGO_SETTINGS_MODULE=config.settings.production $(VENV)/bin/gunicorn config.wsgi:application \
	  --bind $(BIND) --workers $(WEB_CONCURRENCY) --timeout 60 --access-logfile - --error-logfile -

# In parallel, one worker per core; the servers in subprocesses (marked slow) share one worker,
# which prepares their site once (tests/calibration/conftest.py).
PYTEST := $(PY) -m pytest -n auto --dist loadgroup --durations=25
test: install-test system-deps
	$(PYTEST)

# The same suite on the PostgreSQL server of this machine (what CI runs second).
PG_URL ?= postgres://calibration:calibration@127.0.0.1:5432/calibration
test-postgres: install-test system-deps
	bash scripts/postgres-setup.sh
	DATABASE_URL=$(PG_URL) $(PYTEST)

# The OpenAPI schema as the contract: schemathesis, all checks, every operation (own venv: its
# hypothesis may differ from the suite's pin).
schemathesis: install system-deps
	bash scripts/schemathesis.sh

lint: install-test
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports

# Mutation testing of the code that makes the main claims true (scripts/mutate.py: its table says what is
# mutated and which tests run against it); by hand, not in CI. ONLY=path[,path]: those modules alone.
mutate: install-test
	nice -n 10 $(PY) scripts/mutate.py $(if $(ONLY),--only $(ONLY))

bench: install
	$(PY) bench/reduce.py
	$(PY) bench/pages.py
	$(PY) bench/certificate.py
	$(PY) bench/drafts_ahead.py
	$(PY) bench/adjust.py
	$(PY) bench/verify.py

# The production configuration under load on this machine's PostgreSQL (bench/load.py; 127.0.0.1 only).
$(VENV)/.installed-bench: $(VENV)/.installed requirements-bench.txt
	$(PY) -m pip install --quiet -r requirements-bench.txt
	touch $@

bench-load: $(VENV)/.installed-bench
	$(PY) bench/load.py

bench-faults: $(VENV)/.installed-bench
	$(PY) bench/load.py --faults

# Every bench of bench/ at smoke size, in a few minutes: each runs and its checks hold (scripts/bench_smoke.py;
# load.py's fault run on a PostgreSQL server of its own, on 127.0.0.1:18543, and gunicorn on 127.0.0.1:18565).
bench-smoke: $(VENV)/.installed-bench $(VENV)/.installed-test system-deps
	$(PY) scripts/bench_smoke.py

# A consistent backup of the database named by DATABASE_URL (records, uploaded files, issued PDFs).
backup: install
	$(PY) manage.py backup

restore: install
	@test -n "$(FILE)" || (echo "usage: make restore FILE=backups/lab-....tar.gz" && exit 2)
	$(PY) manage.py restore "$(FILE)"

clean:
	rm -rf $(VENV) db.sqlite3 .pytest_cache .hypothesis
