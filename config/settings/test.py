"""Settings of the test suite: the base settings with a fast password hasher."""

import os
import tempfile
from pathlib import Path

from config.settings.base import *  # noqa: F403

# PBKDF2 is slow on purpose; tests that log users in need not be.
PASSWORD_HASHERS = ["django.contrib.auth.hashers.MD5PasswordHasher"]


if DATABASES["default"]["ENGINE"] == "django.db.backends.sqlite3":  # noqa: F405
    # A file, not shared memory, so that parallel transactions wait for each other; one per test
    # run, so that two runs side by side do not share it; in the temporary folder, so that a
    # killed run leaves nothing in the repository.
    DATABASES["default"]["TEST"] = {  # noqa: F405
        "NAME": str(Path(tempfile.gettempdir()) / f"calibration-test-db-{os.getpid()}.sqlite3")}

# Figures are keyed by the SHA-256 of what they show: kept in the process across tests (the
# database's cache rolls back with each test, and every test would draw the same figures again).
CACHES = {**CACHES, "figures": {"BACKEND": "django.core.cache.backends.locmem.LocMemCache",  # noqa: F405
                                "LOCATION": "figures", "OPTIONS": {"MAX_ENTRIES": 2_000}}}

# Stored files of a test run in a folder of their own, removed with the machine's temporary files.
MEDIA_ROOT = Path(tempfile.mkdtemp(prefix="calibration-test-media-"))

# The laboratory's signing key: a demo CA and signer of the test run's own, made once (the first process
# that reads these settings) and passed to the processes it starts through the environment, so that the
# suite's servers and workers sign with the same key that the tests trust.
if not os.environ.get("SIGNING_KEY_FILE"):
    from reports.demo_keys import environment, make_demo_signer, make_demo_tsa

    _folder = Path(tempfile.mkdtemp(prefix="calibration-test-signer-"))
    os.environ.update(environment({**make_demo_signer(_folder, LAB_NAME), **make_demo_tsa(_folder, LAB_NAME)}))  # noqa: F405
SIGNING_KEY_FILE = os.environ["SIGNING_KEY_FILE"]
SIGNING_CERT_FILE = os.environ["SIGNING_CERT_FILE"]
SIGNING_CHAIN_FILE = os.environ["SIGNING_CHAIN_FILE"]
SIGNING_CRL_FILE = os.environ.get("SIGNING_CRL_FILE", "")
# and its timestamp authority, in the process (a demo's): every signature of the suite is PAdES-B-LTA
TSA_KEY_FILE = os.environ.get("TSA_KEY_FILE", "")
TSA_CERT_FILE = os.environ.get("TSA_CERT_FILE", "")
TSA_CHAIN_FILE = os.environ.get("TSA_CHAIN_FILE", "")

# Drafts typeset ahead in a background thread (reports/drafts.py): off, so that no test's server or
# database is written by a thread it does not wait for; tests/reports/test_drafts_ahead.py turns it on.
DRAFTS_AHEAD = False
