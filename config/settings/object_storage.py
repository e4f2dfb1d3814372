"""The file storage and the backup storage in an S3-compatible bucket (``STORAGE=s3``), from the environment.

    S3_BUCKET              the bucket (required); it must exist: the application never creates one
    S3_ENDPOINT_URL        unset for AWS S3; e.g. https://minio.lab.example:9000, https://rgw.lab.example
    S3_REGION              e.g. eu-central-1 (MinIO and Ceph RGW accept any, us-east-1 by default)
    S3_ADDRESSING_STYLE    "path" (bucket in the path: MinIO, most Ceph RGW) or "virtual"; unset: boto3's choice
    AWS_ACCESS_KEY_ID, AWS_SECRET_ACCESS_KEY   both or neither (neither: boto3's chain, e.g. an instance role)
    S3_BACKUP_BUCKET       the backups' bucket (default: S3_BUCKET); under "backups/" either way
    S3_TIMEOUT_S           seconds to connect and for each answer (default 5)

Objects are written without an ACL (the bucket's own: private) and are never given a URL: the pages and the
API read their bytes and answer them after their permission checks (calibration/views.py, reports/views.py).
"""

from django.core.exceptions import ImproperlyConfigured

BACKEND = "storages.backends.s3.S3Storage"
FILES = "files"  # the stored files' keys begin files/, the backups' backups/: one bucket can hold both
BACKUPS = "backups"


def s3_storages(environ) -> tuple[dict, dict]:
    """``STORAGES["default"]`` and ``STORAGES["backups"]`` for ``STORAGE=s3``."""
    from botocore.config import Config

    bucket = environ.get("S3_BUCKET", "").strip()
    if not bucket:
        raise ImproperlyConfigured("STORAGE=s3 needs S3_BUCKET, the bucket's name (README, Serving in production)")
    key, secret = environ.get("AWS_ACCESS_KEY_ID", ""), environ.get("AWS_SECRET_ACCESS_KEY", "")
    if bool(key) != bool(secret):
        raise ImproperlyConfigured("AWS_ACCESS_KEY_ID and AWS_SECRET_ACCESS_KEY go together: "
                                   f"{'AWS_SECRET_ACCESS_KEY' if key else 'AWS_ACCESS_KEY_ID'} is not set")
    style = environ.get("S3_ADDRESSING_STYLE", "") or None
    if style not in (None, "path", "virtual"):
        raise ImproperlyConfigured(f"S3_ADDRESSING_STYLE must be path or virtual; got {style!r}")
    endpoint = environ.get("S3_ENDPOINT_URL", "") or None
    if endpoint is not None and not endpoint.startswith(("http://", "https://")):
        raise ImproperlyConfigured(f"S3_ENDPOINT_URL must be an http:// or https:// address; got {endpoint!r}")
    text = environ.get("S3_TIMEOUT_S", "5")
    try:
        timeout = float(text)
    except ValueError:
        timeout = 0.0
    if not 0 < timeout <= 300:  # NaN too
        raise ImproperlyConfigured(f"S3_TIMEOUT_S must be a number of seconds from 0 to 300; got {text!r}")
    options = {
        "endpoint_url": endpoint,
        "region_name": environ.get("S3_REGION", "") or None,
        "access_key": key or None,
        "secret_key": secret or None,
        "default_acl": None,  # no ACL of ours: the bucket's (private); never public-read
        "querystring_auth": True,  # were a URL ever made, it would be signed and expire
        # a storage that does not answer is said so within seconds (readiness, /healthz, a 503 page), and one
        # retry rides out a dropped connection
        "client_config": Config(connect_timeout=timeout, read_timeout=timeout, s3={"addressing_style": style},
                                signature_version="s3v4", retries={"max_attempts": 2, "mode": "standard"}),
    }
    # A stored file's name is its SHA-256: the same name is the same bytes, and an object is written whole or
    # not at all, so it is written over (no second question whether the name is taken); a backup's name is its
    # time, and one of the same second gets another name, as in a folder.
    files = {"BACKEND": BACKEND, "OPTIONS": {**options, "bucket_name": bucket, "location": FILES,
                                             "file_overwrite": True}}
    backups = {"BACKEND": BACKEND, "OPTIONS": {**options, "bucket_name": environ.get("S3_BACKUP_BUCKET", "").strip()
                                               or bucket, "location": BACKUPS, "file_overwrite": False}}
    return files, backups
