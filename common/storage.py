"""Uploaded files and issued PDFs, kept through Django's storage API.

A file is stored under the SHA-256 of its bytes (``rtables/ab/ab12….csv``):
written once, never overwritten, and the same bytes are stored once however
often they arrive. The database row that refers to it keeps the name and the
digest, and every read checks the bytes against the digest, so a file
changed or damaged on the storage is reported, never served.

The storage is ``STORAGES["default"]``: a local folder (``MEDIA_ROOT``) unless
another backend is configured, e.g. a shared file system or an S3-compatible
bucket for several application servers (``STORAGE=s3``,
config/settings/object_storage.py); the backups have ``STORAGES["backups"]``
(``BACKUP_DIR``, or the bucket's ``backups/``). Nothing here knows a path on
the disk: every read and write goes through Django's storage API, so a
second server reads what the first wrote, and every SHA-256 check reads the
storage itself, never a copy kept here.

Only names of the lab's own shape are stored or read (``folder/ab/<sha256>.ext``,
``check_name``): a name with ``..``, an absolute path or anything else a
database row or a backup's manifest might carry is refused before the
storage sees it. A storage that cannot be reached (a bucket missing, a key
refused, an endpoint down, a folder not writable) raises ``StorageUnavailable``
with the reason in words; config/errors.py answers it as a 503 page, and
``unavailable()`` says it for readiness, ``check`` and ``/healthz``.

A file is written as the last step of the transaction that refers to it,
before it commits (never after: a crash in between would leave a record
without its file). If the commit itself fails, the file stays behind
unreferenced: harmless, nothing points to it, and ``manage.py
verify_storage`` lists it.
"""

import hashlib
import os
import re
import time
from contextlib import contextmanager

from django.conf import settings
from django.core.files.base import ContentFile
from django.core.files.storage import FileSystemStorage, storages


class StoredFileDamaged(Exception):
    """A stored file is missing or its bytes no longer match their SHA-256."""


class StorageUnavailable(Exception):
    """The file storage cannot be reached or refuses the application: ``reason`` in words (no names, for
    public answers), ``where`` the storage (a bucket, a folder)."""

    def __init__(self, reason: str, where: str):
        self.reason, self.where = reason, where
        super().__init__(f"{where}: {reason}")


# The names the lab gives (name_for): a folder of lower-case letters, "-" and "_", the digest's first two hex
# digits, the digest, and a known suffix; nothing that could climb out of the storage or name another's object.
NAME = re.compile(r"[a-z][a-z_-]{0,39}/[0-9a-f]{2}/[0-9a-f]{64}(\.[a-z0-9]{1,10}){0,2}")


def check_name(name: str) -> str:
    """``name`` if it is a storage name of the lab's shape (``rtables/ab/ab12….csv``); else ValueError."""
    if not isinstance(name, str) or not NAME.fullmatch(name):
        raise ValueError(f"{name!r} is not a stored file's name (folder/ab/<sha256>.ext): refused")
    _folder, prefix, rest = name.split("/")
    if not rest.startswith(prefix):
        raise ValueError(f"{name!r} is not a stored file's name (its folder is not its digest's first two "
                         "digits): refused")
    return name


def _storage():
    return storages["default"]


def where(backend) -> str:
    """The storage in words, for messages: its bucket and endpoint, or its folder."""
    bucket = getattr(backend, "bucket_name", None)
    if bucket is not None:
        endpoint = getattr(backend, "endpoint_url", None)
        return f"the S3 bucket {bucket}" + (f" at {endpoint}" if endpoint else "")
    location = getattr(backend, "location", None)
    return f"the folder {location}" if location else f"the storage {type(backend).__name__}"


def describe(error: Exception) -> str | None:
    """What stops the storage, in words, when ``error`` (or what it was raised from: boto3's upload wraps the
    answer it got) is the storage's own fault (unreachable, refused, misconfigured); None for anything else (a
    missing file is not the storage's fault)."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, FileNotFoundError):  # a missing file, whatever answer the client turned into it
            return None
        reason = _described(error)
        if reason is not None:
            return reason
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return None


def _described(error: Exception) -> str | None:
    try:
        from botocore import exceptions as boto
    except ImportError:  # no S3 client installed: only a folder's faults
        boto = None
    if boto is not None:
        if isinstance(error, boto.ClientError):
            code = error.response.get("Error", {}).get("Code", "")
            status = error.response.get("ResponseMetadata", {}).get("HTTPStatusCode")
            if code in ("NoSuchKey", "404"):  # an object missing, not the storage
                return None
            return {"NoSuchBucket": "the bucket does not exist (S3_BUCKET)",
                    "InvalidAccessKeyId": "the storage does not know the access key (AWS_ACCESS_KEY_ID)",
                    "SignatureDoesNotMatch": "the secret key is not the access key's (AWS_SECRET_ACCESS_KEY)",
                    "AccessDenied": "the storage refuses the access key this access (its policy)",
                    "PermanentRedirect": "the bucket is in another region (S3_REGION)",
                    "AuthorizationHeaderMalformed": "the bucket is in another region (S3_REGION)",
                    }.get(code, f"the storage answered {status} {code}".rstrip())
        if isinstance(error, boto.NoCredentialsError | boto.PartialCredentialsError):
            return "no credentials for the storage (AWS_ACCESS_KEY_ID, AWS_SECRET_ACCESS_KEY)"
        if isinstance(error, boto.ConnectionError | boto.HTTPClientError):
            return "the storage does not answer (S3_ENDPOINT_URL, S3_TIMEOUT_S)"
        if isinstance(error, boto.BotoCoreError):
            return f"the storage's client failed: {error}"
    if isinstance(error, PermissionError):
        return "the application may not read or write it (its permissions)"
    if isinstance(error, OSError) and not isinstance(error, FileNotFoundError):
        return f"{error.strerror or error}"
    return None


@contextmanager
def reaching(backend):
    """Run storage calls on ``backend``; a fault of the storage itself raised as ``StorageUnavailable``."""
    try:
        yield backend
    except Exception as error:
        reason = describe(error)
        if reason is None:
            raise
        raise StorageUnavailable(reason, where(backend)) from error


def unavailable(backend=None) -> StorageUnavailable | None:
    """What stops ``backend`` (the file storage by default) being used, or None: it is listed, which a missing
    bucket, refused credentials or an endpoint down fail (a missing file would not)."""
    backend = backend or _storage()
    try:
        with reaching(backend):
            backend.listdir("")
    except StorageUnavailable as error:
        return error
    except FileNotFoundError:  # a folder not made yet: made by the first file stored
        return None
    return None


def _read(name: str) -> bytes:
    backend = _storage()
    with reaching(backend), backend.open(check_name(name), "rb") as file:
        return file.read()


def name_for(folder: str, digest: str, suffix: str = "") -> str:
    return f"{folder}/{digest[:2]}/{digest}{suffix}"


def store(folder: str, content: bytes, suffix: str = "") -> tuple[str, str]:
    """Store ``content`` once; its storage name and SHA-256."""
    digest = hashlib.sha256(content).hexdigest()
    name = name_for(folder, digest, suffix)
    put(name, content, digest)
    return name, digest


def put(name: str, content: bytes, digest: str) -> None:
    """Store ``content`` as ``name`` unless those bytes are there already (a restore uses this)."""
    if hashlib.sha256(content).hexdigest() != digest:
        raise StoredFileDamaged(f"the bytes for {name} do not match their SHA-256 {digest}")
    check_name(name)
    storage = _storage()
    with reaching(storage):
        _put(storage, name, content, digest)


def _put(storage, name: str, content: bytes, digest: str) -> None:
    for _attempt in range(20):
        if not storage.exists(name):
            saved = storage.save(name, ContentFile(content))
            if saved == name:
                return
            storage.delete(saved)  # the same bytes arrived from elsewhere meanwhile
        if hashlib.sha256(_read(name)).hexdigest() == digest:
            return
        time.sleep(0.05)  # another process may still be writing the same bytes
    # Still not the bytes its name says: left half-written by a writer that
    # died (whose transaction therefore never committed). Write it again.
    storage.delete(name)
    storage.save(name, ContentFile(content))


def keep(backend, name: str, file) -> str:
    """Save ``file`` as ``name`` in ``backend`` (a backup into the backup storage); the name it got there (another
    when the name is taken)."""
    with reaching(backend):
        return backend.save(name, file)


def read(name: str, sha256: str) -> bytes:
    """The bytes stored as ``name``, checked against ``sha256``."""
    try:
        check_name(name)
    except ValueError as error:
        raise StoredFileDamaged(f"stored file {error}") from None
    try:
        content = _read(name)
    except FileNotFoundError:
        # an object store answers a missing bucket as it answers a missing object: which was it?
        trouble = unavailable()
        if trouble is not None:
            raise trouble from None
        raise StoredFileDamaged(f"stored file {name} is missing") from None
    if hashlib.sha256(content).hexdigest() != sha256:
        raise StoredFileDamaged(f"stored file {name} does not match its SHA-256 {sha256}")
    return content


def all_names(folder: str = "") -> list[str]:
    """Every file name in the storage under ``folder`` (for ``verify_storage``)."""
    backend = _storage()
    if hasattr(backend, "bucket_name"):  # an object store lists its keys whole, a thousand an answer
        with reaching(backend):
            return _keys(backend, folder)
    try:
        with reaching(backend):
            folders, files = backend.listdir(folder)
    except FileNotFoundError:  # nothing stored yet
        return []
    names = [f"{folder}/{f}" if folder else f for f in files]
    for sub in folders:
        names.extend(all_names(f"{folder}/{sub}" if folder else sub))
    return names


def _keys(backend, folder: str, *, times: bool = False) -> list:
    """The names under ``folder`` of django-storages' S3 backend, from one paginated listing of its keys: walking
    it folder by folder (``listdir``) would ask once for each of the 256 two-digit folders of every kind. With
    ``times``, (name, time written) pairs, as the listing gives them."""
    root = backend.location.strip("/")
    prefix = "/".join(part for part in (root, folder.strip("/")) if part)
    skip = len(root) + 1 if root else 0
    pages = backend.connection.meta.client.get_paginator("list_objects_v2").paginate(
        Bucket=backend.bucket_name, Prefix=f"{prefix}/" if prefix else "")
    entries = [entry for page in pages for entry in page.get("Contents", ()) if not entry["Key"].endswith("/")]
    if times:
        return [(entry["Key"][skip:], entry["LastModified"]) for entry in entries]
    return [entry["Key"][skip:] for entry in entries]


def newest(names: list[str], count: int, backend=None) -> list[str]:
    """The ``count`` newest of ``names`` in ``backend`` (the file storage by default), by the time each was
    written; all of them, as given, from a storage that keeps no times. An object store's times come from one
    listing, not a question per file."""
    backend = backend or _storage()
    with reaching(backend):
        if hasattr(backend, "bucket_name"):
            wanted = set(names)
            folders = {name.partition("/")[0] if "/" in name else "" for name in names}  # one listing a kind
            written = dict(pair for folder in folders for pair in _keys(backend, folder, times=True)
                           if pair[0] in wanted)
            return sorted((name for name in names if name in written), key=written.get, reverse=True)[:count]
        try:
            return sorted(names, key=backend.get_modified_time, reverse=True)[:count]
        except NotImplementedError:  # a storage without times: every file is read
            return names


class BackupFolderStorage(FileSystemStorage):
    """The backups' storage with ``STORAGE=local``: the folder ``BACKUP_DIR``, read when first used and again
    when the setting changes (as Django's own storage follows ``MEDIA_ROOT``)."""

    @property
    def base_location(self):
        return self._value_or_setting(self._location, settings.BACKUP_DIR)

    @property
    def location(self):
        return os.path.abspath(self.base_location)
