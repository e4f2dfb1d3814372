"""Settings of the calibration laboratory.

Everything that differs between a laptop and a production server comes from
the environment; unset, the defaults give a local development server on an
embedded SQLite database.

    DATABASE_URL         e.g. postgres://user:password@127.0.0.1:5432/calibration
                         (default: sqlite:///db.sqlite3 beside manage.py)
    DJANGO_SECRET_KEY    required when DJANGO_DEBUG is off
    DJANGO_DEBUG         "1" (default) or "0"
    DJANGO_ALLOWED_HOSTS comma-separated (default: localhost,127.0.0.1)
    LAB_NAME, LAB_ADDRESS  the laboratory's name and address
    LAB_COUNTRY          its ISO 3166-1 alpha-2 country code (required outside a demo; the demo's is US)
    LAB_DEMO             1: a demo laboratory, its certificates printed SPECIMEN (default 1 here, 0 in production)
    MEDIA_ROOT           where uploaded files and issued PDFs are kept (default: media/)
    SIGNING_KEY_FILE, SIGNING_CERT_FILE, SIGNING_CHAIN_FILE   the laboratory's signing key and X.509
                         certificate (PEM), and the certificates above it up to the root (PEM)
    SIGNING_PKCS12_FILE  instead of the three: one PKCS#12 file with the key, the certificate and the chain
    SIGNING_KEY_PASSPHRASE  the passphrase of an encrypted key or PKCS#12 file
    SIGNING_TRUST_FILE   the root certificates a verification trusts (PEM; default: the self-signed ones of
                         the chain), the present root and any earlier one whose certificates are still checked
    SIGNING_CRL_FILE     the CRLs of the signing CA (PEM or DER), newest first: embedded in each signature
                         and used by a verification (default: fetched from the addresses the certificates name)
    TSA_URL              the RFC 3161 timestamp authority that timestamps every PDF signature (PAdES-B-T)
    TSA_TRUST_FILE       the roots a verification trusts for timestamps (PEM)
    SIGNATURE_LEVEL      "B-LTA" (default: a timestamp, the revocation data and a document timestamp; a TSA
                         required outside a demo), "B-LT" (no document timestamp), "B-T" (no revocation
                         data) or "B-B" (no timestamp)
    STORAGE              local (default: MEDIA_ROOT and BACKUP_DIR) or s3 (S3_BUCKET, S3_ENDPOINT_URL, S3_REGION,
                         AWS_ACCESS_KEY_ID, AWS_SECRET_ACCESS_KEY; README, Serving in production)
    DJANGO_STORAGE_BACKEND, DJANGO_STORAGE_OPTIONS  another storage for the files
"""

import datetime
import hashlib
import json
import os
import re
from pathlib import Path

import dj_database_url
from django.core.exceptions import ImproperlyConfigured

from calibration.reduction.adjustment import stated

BASE_DIR = Path(__file__).resolve().parent.parent.parent

DEBUG = os.environ.get("DJANGO_DEBUG", "1") == "1"
# With DEBUG on, a failed request's debug page (it shows the settings) is a superuser's alone (config/errors.py).
DEFAULT_EXCEPTION_REPORTER = "config.errors.LabExceptionReporter"
SECRET_KEY = os.environ.get("DJANGO_SECRET_KEY", "")
if not SECRET_KEY:
    if not DEBUG:
        raise ImproperlyConfigured("DJANGO_SECRET_KEY must be set when DJANGO_DEBUG is 0")
    SECRET_KEY = "development-only-key-never-used-in-production"
ALLOWED_HOSTS = [h for h in os.environ.get("DJANGO_ALLOWED_HOSTS", "localhost,127.0.0.1").split(",") if h]

INSTALLED_APPS = [
    "django.contrib.admin",
    "django.contrib.auth",
    "django.contrib.contenttypes",
    "django.contrib.sessions",
    "django.contrib.messages",
    "django.contrib.staticfiles",
    "django.contrib.humanize",
    "rest_framework",
    "rest_framework.authtoken",
    "drf_spectacular",
    "drf_spectacular_sidecar",
    "simple_history",
    "axes",
    "accounts",
    "equipment",
    "calibration",
    "reports",
    "audit",
]

MIDDLEWARE = [
    "django.middleware.security.SecurityMiddleware",
    "config.security.SecurityHeadersMiddleware",
    # NUL characters refused with 400 before anything passes them to the database
    "config.security.NulByteMiddleware",
    "config.errors.UnavailableMiddleware",
    # Django's, with a session that cannot be saved while the database restarts answered 503
    "config.errors.SessionMiddleware",
    "django.middleware.common.CommonMiddleware",
    "django.middleware.csrf.CsrfViewMiddleware",
    "django.contrib.auth.middleware.AuthenticationMiddleware",
    # Cache-Control: private, no-store on what a signed-in user sees (private on their downloads)
    "config.security.PrivateCacheMiddleware",
    # bodies capped before a view reads them (after authentication: staff may send more)
    "config.security.RequestSizeMiddleware",
    "django.contrib.messages.middleware.MessageMiddleware",
    # a signed-in session idle for SESSION_IDLE_S ends (it says so in a message)
    "config.security.IdleTimeoutMiddleware",
    # the list a user last saw, where a record's breadcrumbs start
    "calibration.breadcrumbs.RememberListMiddleware",
    "django.middleware.clickjacking.XFrameOptionsMiddleware",
    # who made a change, for the field-level history of every record
    "simple_history.middleware.HistoryRequestMiddleware",
    # login throttling: last, so that it sees every refused login
    "axes.middleware.AxesMiddleware",
]

AUTHENTICATION_BACKENDS = [
    "axes.backends.AxesStandaloneBackend",
    "accounts.throttling.UsernameThrottleBackend",
    "django.contrib.auth.backends.ModelBackend",
]
# After 5 failed logins for one username from one address, that pair is locked
# for 15 minutes, even for the right password: the login pages, the API's
# token endpoint and the signing password alike.
AXES_FAILURE_LIMIT = int(os.environ.get("AXES_FAILURE_LIMIT", "5"))
AXES_COOLOFF_TIME = float(os.environ.get("AXES_COOLOFF_MINUTES", "15")) / 60
AXES_COOLOFF_TIME_DELTA = datetime.timedelta(hours=AXES_COOLOFF_TIME)
AXES_LOCKOUT_PARAMETERS = [["username", "ip_address"]]
# A signing password's failures are counted apart from the account's logins (accounts/reentry.py).
AXES_USERNAME_CALLABLE = "accounts.reentry.axes_username"
# Beside it, once one username has failed this many times in the cool-off from all addresses
# together, logins from addresses it has never used wait a delay that doubles with each further
# failure; addresses it has used and the signing form are not slowed (accounts/throttling.py).
AXES_USERNAME_FAILURE_LIMIT = int(os.environ.get("AXES_USERNAME_FAILURE_LIMIT", "50"))
# Behind N reverse proxies (TLS termination, load balancer) the client's address is the
# N-th from the right of X-Forwarded-For (common/clients.py); 0 when clients connect directly.
TRUSTED_PROXY_COUNT = int(os.environ.get("TRUSTED_PROXY_COUNT", "0"))
AXES_CLIENT_IP_CALLABLE = "common.clients.client_address"
# Request bodies: signed-in users (uploads of r-tables and calibrator files), anonymous ones
# (a PDF to verify, a login form). Set the proxy's limit (nginx client_max_body_size) to the first.
MAX_REQUEST_BYTES = int(os.environ.get("MAX_REQUEST_BYTES", str(16 * 1024 * 1024)))
MAX_ANONYMOUS_REQUEST_BYTES = int(os.environ.get("MAX_ANONYMOUS_REQUEST_BYTES", str(2 * 1024 * 1024)))
# Anonymous verification: requests per address and minute.
VERIFY_RATE_PER_MINUTE = int(os.environ.get("VERIFY_RATE_PER_MINUTE", "20"))
# Files checked on the verify pages: per address and minute; each check runs in a child process with these
# limits of CPU time and memory (common/confined.py), past which it "could not be checked".
VERIFY_UPLOADS_PER_MINUTE = int(os.environ.get("VERIFY_UPLOADS_PER_MINUTE", "6"))
FILE_CHECK_CPU_SECONDS = float(os.environ.get("FILE_CHECK_CPU_SECONDS", "5"))
FILE_CHECK_MEMORY_MB = int(os.environ.get("FILE_CHECK_MEMORY_MB", "256"))
AXES_LOCKOUT_TEMPLATE = "registration/locked_out.html"
AXES_RESET_ON_SUCCESS = True
AXES_ENABLE_ADMIN = True

ROOT_URLCONF = "config.urls"

TEMPLATES = [
    {
        "BACKEND": "django.template.backends.django.DjangoTemplates",
        "DIRS": [BASE_DIR / "templates"],
        "APP_DIRS": True,
        "OPTIONS": {
            "context_processors": [
                "django.template.context_processors.request",
                "django.contrib.auth.context_processors.auth",
                "django.contrib.messages.context_processors.messages",
                "accounts.context_processors.laboratory",
                "config.context_processors.waiting",
            ],
        },
    },
]

WSGI_APPLICATION = "config.wsgi.application"

DATABASES = {
    "default": dj_database_url.parse(
        os.environ.get("DATABASE_URL", f"sqlite:///{BASE_DIR / 'db.sqlite3'}"),
        conn_max_age=int(os.environ.get("DATABASE_CONN_MAX_AGE", "0")),
        conn_health_checks=True,  # a connection lost in a database restart is replaced, not reused
    )
}
if DATABASES["default"]["ENGINE"] == "django.db.backends.sqlite3":
    # Writers take the lock when their transaction begins and wait for each
    # other, instead of failing midway with "database is locked".
    DATABASES["default"].setdefault("OPTIONS", {}).update({"transaction_mode": "IMMEDIATE", "timeout": 30})
DEFAULT_AUTO_FIELD = "django.db.models.BigAutoField"

# The cache (drawn figures) lives in the database too: any worker of any
# application server finds what another drew. Its table comes with the
# migrations (calibration/migrations/0009_cache_table.py).
# A calibration's draft certificate typeset in the background when it becomes ready (reports/drafts.py), so
# that the reviewer's first preview is a cache hit.
DRAFTS_AHEAD = os.environ.get("DRAFTS_AHEAD", "1") == "1"

CACHES = {
    "default": {
        "BACKEND": "django.core.cache.backends.db.DatabaseCache",
        "LOCATION": "calibration_cache",
        "OPTIONS": {"MAX_ENTRIES": 20_000},
    },
    # The drawn figures of stored reductions (calibration/plots.py): keyed by the SHA-256 of what
    # they show, so any cache that all servers share will do; here the same table, its own keys.
    "figures": {
        "BACKEND": "django.core.cache.backends.db.DatabaseCache",
        "LOCATION": "calibration_cache",
        "KEY_PREFIX": "figures",
        "OPTIONS": {"MAX_ENTRIES": 20_000},
    },
}

# Argon2id first, as Django recommends: memory-hard (100 MiB, 2 passes), and faster to check than PBKDF2 at
# 1,000,000 iterations (0.13 s against 0.30 s here), which a signature pays on every issue. Accounts hashed
# with PBKDF2 still log in and are rehashed with Argon2id when they do.
PASSWORD_HASHERS = [
    "django.contrib.auth.hashers.Argon2PasswordHasher",
    "django.contrib.auth.hashers.PBKDF2PasswordHasher",
    "django.contrib.auth.hashers.PBKDF2SHA1PasswordHasher",
    "django.contrib.auth.hashers.ScryptPasswordHasher",
]

AUTH_PASSWORD_VALIDATORS = [
    {"NAME": "django.contrib.auth.password_validation.UserAttributeSimilarityValidator"},
    {"NAME": "django.contrib.auth.password_validation.MinimumLengthValidator"},
    {"NAME": "django.contrib.auth.password_validation.CommonPasswordValidator"},
    {"NAME": "django.contrib.auth.password_validation.NumericPasswordValidator"},
]
SECURE_REFERRER_POLICY = "same-origin"
X_FRAME_OPTIONS = "DENY"
SECURE_CONTENT_TYPE_NOSNIFF = True
LOGIN_URL = "login"
LOGIN_REDIRECT_URL = "home"
LOGOUT_REDIRECT_URL = "login"

LANGUAGE_CODE = "en-gb"
TIME_ZONE = "UTC"
USE_I18N = True
USE_TZ = True

STATIC_URL = "static/"
STATICFILES_DIRS = [BASE_DIR / "static"]
STATIC_ROOT = Path(os.environ.get("DJANGO_STATIC_ROOT", BASE_DIR / "staticfiles"))

# Uploaded r-tables, fiducial and calibrator files, equipment certificates, issued PDFs and DCCs
# (common/storage.py), and backups (audit/backup.py), through Django's storage API only:
#   STORAGE=local (default)  the folders MEDIA_ROOT and BACKUP_DIR
#   STORAGE=s3               an S3-compatible bucket (AWS S3, MinIO, Ceph RGW): the files under "files/",
#                            the backups under "backups/" (of S3_BACKUP_BUCKET if set); private objects,
#                            never a public URL: every download goes through the application's permissions
#   S3_BUCKET, S3_ENDPOINT_URL (unset: AWS), S3_REGION, S3_ADDRESSING_STYLE (path or virtual),
#   AWS_ACCESS_KEY_ID, AWS_SECRET_ACCESS_KEY (unset: boto3's own chain, e.g. an instance role),
#   S3_TIMEOUT_S (5: connecting and each answer; a storage that does not answer is reported, not waited for)
# or any other Django storage backend with its options as JSON (DJANGO_STORAGE_BACKEND, DJANGO_STORAGE_OPTIONS).
MEDIA_ROOT = Path(os.environ.get("MEDIA_ROOT", BASE_DIR / "media"))
# Where ``manage.py backup`` writes by default, and where ``verify_audit`` looks for the newest backup's anchor.
BACKUP_DIR = Path(os.environ.get("BACKUP_DIR", BASE_DIR / "backups"))
STORAGE = os.environ.get("STORAGE", "local")
if STORAGE == "local":
    _files = {"BACKEND": os.environ.get("DJANGO_STORAGE_BACKEND", "django.core.files.storage.FileSystemStorage"),
              "OPTIONS": json.loads(os.environ.get("DJANGO_STORAGE_OPTIONS", "{}"))}
    _backups = {"BACKEND": "common.storage.BackupFolderStorage"}
elif STORAGE == "s3":
    from config.settings.object_storage import s3_storages

    _files, _backups = s3_storages(os.environ)
else:
    raise ImproperlyConfigured(f"STORAGE must be local or s3; got {STORAGE!r}")
STORAGES = {
    "default": _files,
    "backups": _backups,
    "staticfiles": {"BACKEND": "django.contrib.staticfiles.storage.StaticFilesStorage"},
}

# Uploads larger than this are refused before they reach a reader.
DATA_UPLOAD_MAX_MEMORY_SIZE = 25 * 1024 * 1024
FILE_UPLOAD_MAX_MEMORY_SIZE = 2 * 1024 * 1024

LAB_NAME = os.environ.get("LAB_NAME", "Camera Calibration Laboratory")
# The placeholder of the demo and development, never on a real certificate (reports/readiness.py).
LAB_DEMO_ADDRESS = "1 Demo Road, Demo Town (the demo lab; set LAB_ADDRESS)"
LAB_ADDRESS = os.environ.get("LAB_ADDRESS", LAB_DEMO_ADDRESS)
# A demo or development laboratory (make run): its certificates are printed SPECIMEN, and the placeholder
# address above is allowed. Production (config/settings/production.py) is never a demo unless LAB_DEMO=1.
LAB_DEMO = os.environ.get("LAB_DEMO", "1") == "1"
# The laboratory's country, an ISO 3166-1 alpha-2 code (common/countries.py): the DCC states it, and PTB's rule
# checker refuses any other code. Required: readiness blocks a calibration without a real one (reports/readiness.py).
# The demo's is a real code of its own (its seed plates are NBS's), never a placeholder such as XX.
LAB_DEMO_COUNTRY = "US"
LAB_COUNTRY = os.environ.get("LAB_COUNTRY", LAB_DEMO_COUNTRY if LAB_DEMO else "").strip().upper()
# The laboratory's address as its parts, where they are set (the DCC states them beside LAB_ADDRESS, which
# stays the address as printed); empty by default.
LAB_STREET = os.environ.get("LAB_STREET", "")
LAB_POST_CODE = os.environ.get("LAB_POST_CODE", "")
LAB_CITY = os.environ.get("LAB_CITY", "")
# The laboratory's accreditation, where it has one (ISO/IEC 17025 accredited by a body that signed the ILAC MRA):
# the body (e.g. "DAkkS") and the accreditation number (e.g. "D-K-12345-01-00"), stated in the DCC. Empty: none.
LAB_ACCREDITATION_BODY = os.environ.get("LAB_ACCREDITATION_BODY", "")
LAB_ACCREDITATION_NUMBER = os.environ.get("LAB_ACCREDITATION_NUMBER", "")

# The laboratory's signing key (reports/signing.py): every issued PDF is signed PAdES and its DCC with an
# XML signature. Files outside the repository; make run makes a demo CA and signer (manage.py demo_signer).
SIGNING_KEY_FILE = os.environ.get("SIGNING_KEY_FILE", "")
SIGNING_CERT_FILE = os.environ.get("SIGNING_CERT_FILE", "")
SIGNING_CHAIN_FILE = os.environ.get("SIGNING_CHAIN_FILE", "")
SIGNING_PKCS12_FILE = os.environ.get("SIGNING_PKCS12_FILE", "")
SIGNING_KEY_PASSPHRASE = os.environ.get("SIGNING_KEY_PASSPHRASE", "")
SIGNING_TRUST_FILE = os.environ.get("SIGNING_TRUST_FILE", "")
# The signing CA's CRLs: embedded in each PDF signature's /DSS (PAdES-B-LT) and read by every verification, so
# that a certificate revoked after a signature's timestamp leaves it genuine and one revoked before does not.
SIGNING_CRL_FILE = os.environ.get("SIGNING_CRL_FILE", "")
# The timestamp on every PDF signature (PAdES-B-T, reports/signing_keys.py): an RFC 3161 timestamp authority
# over HTTP (TSA_URL), or, in a demo, one of its own in the process (TSA_KEY_FILE, TSA_CERT_FILE and the
# certificates above it, TSA_CHAIN_FILE); TSA_TRUST_FILE the roots a verification trusts for timestamps
# (default: TSA_CHAIN_FILE's self-signed ones and SIGNING_TRUST_FILE's). SIGNATURE_LEVEL: "B-LTA" adds the
# chain's revocation data (/DSS) and a document timestamp over it; "B-B" signs without a timestamp (its
# signatures read as broken once the signer's certificate expires).
TSA_URL = os.environ.get("TSA_URL", "")
TSA_KEY_FILE = os.environ.get("TSA_KEY_FILE", "")
TSA_CERT_FILE = os.environ.get("TSA_CERT_FILE", "")
TSA_CHAIN_FILE = os.environ.get("TSA_CHAIN_FILE", "")
TSA_TRUST_FILE = os.environ.get("TSA_TRUST_FILE", "")
TSA_TIMEOUT_S = float(os.environ.get("TSA_TIMEOUT_S", "10"))
SIGNATURE_LEVEL = os.environ.get("SIGNATURE_LEVEL", "B-LTA")

REST_FRAMEWORK = {
    "DEFAULT_AUTHENTICATION_CLASSES": [
        "accounts.tokens.HashedTokenAuthentication",
        "rest_framework.authentication.SessionAuthentication",
    ],
    "DEFAULT_PERMISSION_CLASSES": ["accounts.permissions.RolePermission"],
    "DEFAULT_PAGINATION_CLASS": "common.pagination.StrictPageNumberPagination",
    "PAGE_SIZE": 50,
    "DEFAULT_SCHEMA_CLASS": "drf_spectacular.openapi.AutoSchema",
    "DEFAULT_PARSER_CLASSES": [
        "common.parsers.StrictJSONParser",
        "rest_framework.parsers.MultiPartParser",
        "rest_framework.parsers.FormParser",
    ],
}
SPECTACULAR_SETTINGS = {
    "TITLE": "Camera calibration laboratory API",
    "DESCRIPTION": "Records, r-table uploads and NBS reductions (Washer 1956). "
                   "Authenticate with `Authorization: Token <token>` from POST /api/v1/token/.",
    "VERSION": "1",
    # The docs page is served from the sidecar's static files: no CDN.
    "SWAGGER_UI_DIST": "SIDECAR",
    "SWAGGER_UI_FAVICON_HREF": "SIDECAR",
    "REDOC_DIST": "SIDECAR",
    "SERVE_INCLUDE_SCHEMA": False,
    "COMPONENT_SPLIT_REQUEST": True,
    "POSTPROCESSING_HOOKS": ["drf_spectacular.hooks.postprocess_schema_enums", "config.errors.api_error_responses"],
}

# The address of this site as customers reach it, for the verification link on certificates.
SITE_URL = os.environ.get("SITE_URL", "http://127.0.0.1:8000")

# Invitations (the link with which a new account chooses its password) go to the invitee by email, never
# to the page of the one who invited them. Unset, the mails are written as files under var/mail/ (the demo's
# outbox, README "Accounts"); production sets EMAIL_BACKEND=django.core.mail.backends.smtp.EmailBackend
# with EMAIL_HOST, EMAIL_PORT, EMAIL_HOST_USER, EMAIL_HOST_PASSWORD, EMAIL_USE_TLS.
EMAIL_BACKEND = os.environ.get("EMAIL_BACKEND", "django.core.mail.backends.filebased.EmailBackend")
EMAIL_FILE_PATH = os.environ.get("EMAIL_FILE_PATH", str(BASE_DIR / "var" / "mail"))
EMAIL_HOST = os.environ.get("EMAIL_HOST", "localhost")
EMAIL_PORT = int(os.environ.get("EMAIL_PORT", "25"))
EMAIL_HOST_USER = os.environ.get("EMAIL_HOST_USER", "")
EMAIL_HOST_PASSWORD = os.environ.get("EMAIL_HOST_PASSWORD", "")
EMAIL_USE_TLS = os.environ.get("EMAIL_USE_TLS", "0") == "1"
DEFAULT_FROM_EMAIL = os.environ.get("DEFAULT_FROM_EMAIL", "calibration-lab@localhost")
# A session ends after SESSION_IDLE_S (default 30 minutes) without a request (config.security.IdleTimeout
# Middleware), and after a working day in any case.
SESSION_IDLE_S = int(os.environ.get("SESSION_IDLE_S", str(30 * 60)))
SESSION_COOKIE_AGE = int(os.environ.get("SESSION_MAX_AGE_S", str(12 * 3600)))
# An invitation's (and a password reset's) link works once, for a day.
PASSWORD_RESET_TIMEOUT = int(os.environ.get("PASSWORD_RESET_TIMEOUT_S", str(24 * 3600)))
# The laboratory's standard uncertainties, for a calibrator configuration that states none
# of its own: one measured r (comparator, random), one calibrated collimator angle, pointing
# the central image, the comparator's scale, the plates' flatness. The calibration
# adjustment (certified figures) uses them all.
# Keys of the audit log's HMAC chain and of backup manifests: "id:secret[,id:secret...]", the
# first signs; older ones stay to verify what they signed. Never stored in the database.
# In development a key is derived from SECRET_KEY; production requires AUDIT_KEYS.
AUDIT_KEYS = os.environ.get("AUDIT_KEYS", "") or "dev:" + hashlib.sha256(("audit:" + SECRET_KEY).encode()).hexdigest()
# Events written before the audit log was keyed (plain SHA-256) are accepted up to this id, and
# only these: set it once, on upgrade, to the last such event's id (0: every event is keyed).
AUDIT_UNKEYED_UNTIL = int(os.environ.get("AUDIT_UNKEYED_UNTIL", "0"))
# API tokens expire this many seconds after they were issued (accounts/tokens.py).
API_TOKEN_TTL_S = int(os.environ.get("API_TOKEN_TTL_S", str(8 * 3600)))
# The laboratory's value of each stated input of the adjustment, where a configuration or the camera states none:
# LAB_U_R_MM, LAB_U_BETA_DEG, LAB_U_CENTER_MM, LAB_SCALE_PPM, LAB_FLATNESS_MM, LAB_PLATEN_FLATNESS_MM (one dome
# common to every plate, where the camera records none), LAB_U_TIP_REPEAT_DEG, LAB_U_TEMPERATURE_C,
# LAB_EXPANSION_PPM_PER_K, LAB_DECENTRING_MM, LAB_U_FIDUCIAL_MM (pointing a fiducial mark, per coordinate);
# their defaults are the core's (calibration/reduction/adjustment/stated.py declares each).
for _input in stated.INPUTS:
    _text = os.environ.get(_input.setting, repr(_input.default))
    try:
        _value = float(_text)
    except ValueError:
        raise ImproperlyConfigured(f"{_input.setting} is not a number: {_text!r}") from None
    if not (_input.minimum <= _value <= _input.maximum):  # NaN too
        raise ImproperlyConfigured(f"{_input.setting} must be a number from {_input.minimum:g} to "
                                   f"{_input.maximum:g} ({_input.unit}); got {_text!r}")
    globals()[_input.setting] = _value
# whether the laboratory states it (0 is then a statement, not the absence of one): readiness refuses a
# calibration away from 20 degC whose expansion nobody states
LAB_EXPANSION_STATED = "LAB_EXPANSION_PPM_PER_K" in os.environ
# The evidence for each laboratory setting above that a budget takes: {input: "a certificate, study or document,
# with its date"}, e.g. {"u_r_mm": "repeatability study RS-2026-3 of 2026-05-02"}. Outside a demo, a certificate
# is not issued while an input it budgets has no evidence (its configuration's, its comparator's, or this).
try:
    LAB_UNCERTAINTY_EVIDENCE = json.loads(os.environ.get("LAB_UNCERTAINTY_EVIDENCE", "{}"))
except ValueError as error:
    raise ImproperlyConfigured(f"LAB_UNCERTAINTY_EVIDENCE is not JSON: {error}") from None
if not (isinstance(LAB_UNCERTAINTY_EVIDENCE, dict)
        and all(isinstance(v, str) and re.search(r"\b\d{4}-(0[1-9]|1[0-2])-(0[1-9]|[12]\d|3[01])\b", v)
                for v in LAB_UNCERTAINTY_EVIDENCE.values())):
    raise ImproperlyConfigured('LAB_UNCERTAINTY_EVIDENCE must map inputs to texts with their dates (YYYY-MM-DD): '
                               '{"u_r_mm": "repeatability study RS-3 of 2026-05-02"}')
# Where certificates state the distortion besides the calibrator's own angles (degrees, comma-separated).
LAB_FIELD_ANGLES_DEG = tuple(float(a) for a in os.environ.get("LAB_FIELD_ANGLES_DEG", "7.5,15,22.5,30,35,40").split(",")
                             if a.strip())
