"""Production settings: everything from the environment, secure by default.

    DJANGO_SETTINGS_MODULE=config.settings.production
    DJANGO_SECRET_KEY=...            required
    AUDIT_KEYS=k1:...                required: the audit log's and backups' HMAC key(s), id:secret
    DJANGO_ALLOWED_HOSTS=lab.example.org
    DATABASE_URL=postgres://...
    DJANGO_SSL_REDIRECT=1            0 when a proxy in front already redirects to HTTPS
    DJANGO_HSTS_SECONDS=31536000
"""

import os

from django.core.exceptions import ImproperlyConfigured

os.environ["DJANGO_DEBUG"] = "0"

from config.settings.base import *  # noqa: E402,F403

if not os.environ.get("DJANGO_SECRET_KEY"):
    raise ImproperlyConfigured("DJANGO_SECRET_KEY must be set in production")
if not os.environ.get("AUDIT_KEYS"):
    raise ImproperlyConfigured("AUDIT_KEYS must be set in production (id:secret; README, Serving in production)")
from audit.keys import parse_audit_keys  # noqa: E402 - no model is imported: it only reads the value

parse_audit_keys(os.environ["AUDIT_KEYS"])  # a malformed list or a short secret stops the server here
if not os.environ.get("DJANGO_ALLOWED_HOSTS"):
    raise ImproperlyConfigured("DJANGO_ALLOWED_HOSTS must name this site's host names")
if not os.environ.get("SITE_URL"):
    raise ImproperlyConfigured("SITE_URL must be the address customers reach (https://lab.example.org): every "
                               "certificate prints it in its verification link and QR code")

# A worker keeps its database connection for a minute (checked before each
# reuse, replaced after a database restart): opening one costs ~8 ms a request.
DATABASES["default"]["CONN_MAX_AGE"] = int(os.environ.get("DATABASE_CONN_MAX_AGE", "60"))  # noqa: F405

SECURE_SSL_REDIRECT = os.environ.get("DJANGO_SSL_REDIRECT", "1") == "1"
SECURE_REDIRECT_EXEMPT = [r"^healthz$"]  # the load balancer's checks may come in plain HTTP
SECURE_PROXY_SSL_HEADER = ("HTTP_X_FORWARDED_PROTO", "https")
SECURE_HSTS_SECONDS = int(os.environ.get("DJANGO_HSTS_SECONDS", str(365 * 24 * 3600)))
SECURE_HSTS_INCLUDE_SUBDOMAINS = True
SECURE_HSTS_PRELOAD = os.environ.get("DJANGO_HSTS_PRELOAD", "1") == "1"
SESSION_COOKIE_SECURE = True
CSRF_COOKIE_SECURE = True
SESSION_COOKIE_HTTPONLY = True
CSRF_TRUSTED_ORIGINS = [f"https://{host}" for host in ALLOWED_HOSTS if host and not host.startswith(".")]  # noqa: F405
SILENCED_SYSTEM_CHECKS = []

# Static files served by the application itself (whitenoise), compressed and
# with content hashes in their names, so any app server can answer for them.
MIDDLEWARE.insert(1, "whitenoise.middleware.WhiteNoiseMiddleware")  # noqa: F405
STORAGES["staticfiles"] = {"BACKEND": "whitenoise.storage.CompressedManifestStaticFilesStorage"}  # noqa: F405
# Only the hashed names are kept (the pages ask for those), and neither source maps (a developer's tools)
# nor the certificates' fonts (read by WeasyPrint, not browsers) are compressed: a third of collectstatic's time.
WHITENOISE_KEEP_ONLY_HASHED_FILES = True
WHITENOISE_SKIP_COMPRESS_EXTENSIONS = ["jpg", "jpeg", "png", "gif", "webp", "zip", "gz", "tgz", "bz2", "tbz", "xz",
                                      "br", "swf", "flv", "woff", "woff2", "3gp", "3gpp", "asf", "avi", "m4v", "mov",
                                      "mp4", "mpeg", "mpg", "webm", "wmv", "map", "ttf"]

# No demo address on a real certificate: without LAB_ADDRESS nothing is issued (reports/services.py).
LAB_ADDRESS = os.environ.get("LAB_ADDRESS", "")
LAB_DEMO = os.environ.get("LAB_DEMO", "0") == "1"
# No country but the laboratory's own outside a demo: without LAB_COUNTRY nothing is issued (reports/readiness.py).
LAB_COUNTRY = os.environ.get("LAB_COUNTRY", LAB_DEMO_COUNTRY if LAB_DEMO else "").strip().upper()  # noqa: F405

from config.logging import LOGGING  # noqa: E402,F401
