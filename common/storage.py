"""Uploaded files and issued PDFs, kept through Django's storage API.

A file is stored under the SHA-256 of its bytes (``rtables/ab/ab12….csv``):
written once, never overwritten, and the same bytes are stored once however
often they arrive. The database row that refers to it keeps the name and the
digest, and every read checks the bytes against the digest, so a file
changed or damaged on the storage is reported, never served.

The storage is ``STORAGES["default"]``: a local folder (``MEDIA_ROOT``) unless
another backend is configured, e.g. a shared file system or an object store
for several application servers.

A file is written as the last step of the transaction that refers to it,
before it commits (never after: a crash in between would leave a record
without its file). If the commit itself fails, the file stays behind
unreferenced: harmless, nothing points to it, and ``manage.py
verify_storage`` lists it.
"""

import hashlib
import time

from django.core.files.base import ContentFile
from django.core.files.storage import storages


class StoredFileDamaged(Exception):
    """A stored file is missing or its bytes no longer match their SHA-256."""


def _storage():
    return storages["default"]


def _read(name: str) -> bytes:
    with _storage().open(name, "rb") as file:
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
    storage = _storage()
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


def read(name: str, sha256: str) -> bytes:
    """The bytes stored as ``name``, checked against ``sha256``."""
    try:
        content = _read(name)
    except FileNotFoundError:
        raise StoredFileDamaged(f"stored file {name} is missing") from None
    if hashlib.sha256(content).hexdigest() != sha256:
        raise StoredFileDamaged(f"stored file {name} does not match its SHA-256 {sha256}")
    return content


def all_names(folder: str = "") -> list[str]:
    """Every file name in the storage under ``folder`` (for ``verify_storage``)."""
    try:
        folders, files = _storage().listdir(folder)
    except FileNotFoundError:  # nothing stored yet
        return []
    names = [f"{folder}/{f}" if folder else f for f in files]
    for sub in folders:
        names.extend(all_names(f"{folder}/{sub}" if folder else sub))
    return names
