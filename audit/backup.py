"""Consistent backups of the whole laboratory, and their restoration.

A backup is one consistent copy of the database (SQLite's online backup API,
or ``pg_dump``: one snapshot, for PostgreSQL) and, from the file storage,
every uploaded file and issued PDF the database refers to. Stored files are
never changed or deleted (common/storage.py), so those referred to by
the copy are all there when they are read after it. The archive is a
.tar.gz with the copy, the files under ``files/`` and a manifest that gives
the SHA-256 of each.

Archives are kept in the backup storage (``STORAGES["backups"]``: the folder
``BACKUP_DIR``, or the bucket's ``backups/`` with ``STORAGE=s3``), written and
read through Django's storage API; a local file only when the operator names
one (``backup --output FILE``, ``restore FILE``). The files come from and go
to the file storage through common/storage.py, checked against their SHA-256.
"""

import hashlib
import hmac
import io
import json
import os
import re
import shutil
import sqlite3
import subprocess
import tarfile
import tempfile
from pathlib import Path

from django.core.files import File
from django.core.files.storage import storages
from django.db import connection
from django.utils import timezone

from audit import log as audit
from calibration.models import FiducialFile, RTable
from common import storage
from equipment.models import CalibratorConfiguration, EquipmentCertificate
from reports.models import Certificate

SQLITE = "django.db.backends.sqlite3"
POSTGRES = "django.db.backends.postgresql"


class BackupError(Exception):
    pass


def _settings():
    return connection.settings_dict


def _pg_environment(db) -> dict:
    env = {**os.environ, "PGPASSWORD": db.get("PASSWORD") or ""}
    return env


def _pg_arguments(db) -> list[str]:
    return ["-h", db.get("HOST") or "127.0.0.1", "-p", str(db.get("PORT") or 5432), "-U", db.get("USER") or "postgres"]


def create_backup(output: Path) -> dict:
    """Write a backup archive to the local file ``output``; the manifest it contains."""
    output.parent.mkdir(parents=True, exist_ok=True)
    with open(output, "wb") as handle:
        return _write_archive(handle)


# The names of archives in the backup storage: a plain file name (no folder, nothing that climbs out).
ARCHIVE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,150}\.tar\.gz")


def _backups():
    return storages["backups"]


def check_archive_name(name: str) -> str:
    if not ARCHIVE_NAME.fullmatch(name) or ".." in name:
        raise BackupError(f"{name!r} is not the name of a backup in the backup storage (lab-YYYYMMDD-HHMMSS.tar.gz, "
                          "no folder)")
    return name


def backup_to_storage(name: str) -> tuple[str, dict]:
    """Write a backup archive into the backup storage as ``name``; the name it got and its manifest."""
    check_archive_name(name)
    backend = _backups()
    with tempfile.TemporaryFile() as scratch:  # the archive is written whole, then stored in one piece
        manifest = _write_archive(scratch)
        scratch.seek(0)
        saved = storage.keep(backend, name, File(scratch, name=name))
    return saved, manifest


def stored_backups() -> list[str]:
    """The archives of the backup storage, the newest first (by their time in the storage, else by name)."""
    backend = _backups()
    try:
        with storage.reaching(backend):
            _folders, names = backend.listdir("")
    except FileNotFoundError:  # no backup yet: the folder is made by the first
        return []
    names = sorted((name for name in names if ARCHIVE_NAME.fullmatch(name)), reverse=True)  # the names hold the date
    return storage.newest(names, len(names), backend)


def open_stored_backup(name: str):
    """The archive ``name`` of the backup storage, copied into a temporary file (a tar.gz is read with seeks)."""
    check_archive_name(name)
    backend = _backups()
    copy = tempfile.TemporaryFile()
    try:
        with storage.reaching(backend), backend.open(name, "rb") as stored:
            shutil.copyfileobj(stored, copy, 1024 * 1024)
    except BaseException:
        copy.close()
        raise
    copy.seek(0)
    return copy


def restore_stored_backup(name: str, *, older: bool = False) -> dict:
    """``restore_backup`` of the archive ``name`` of the backup storage."""
    with open_stored_backup(name) as copy:
        return _restore(tarfile.open(fileobj=copy, mode="r:gz"), older=older)


def _write_archive(handle) -> dict:
    """Write a backup archive to the open binary file ``handle``; the manifest it contains."""
    db = _settings()
    # The anchor first: every event up to it is in the copy made after it (read after the copy, it could name
    # an event the copy lacks, and the restored lab would raise a false alarm).
    head = audit.anchor_text()
    with tempfile.TemporaryDirectory() as scratch:
        if db["ENGINE"] == SQLITE:
            copy = Path(scratch) / "database.sqlite3"
            connection.ensure_connection()
            target = sqlite3.connect(copy)
            with target:
                connection.connection.backup(target)  # a consistent copy while the lab works
            target.close()
        elif db["ENGINE"] == POSTGRES:
            copy = Path(scratch) / "database.pgdump"
            done = subprocess.run(["pg_dump", "-Fc", "--no-owner", "-f", str(copy), *_pg_arguments(db), db["NAME"]],
                                  env=_pg_environment(db), capture_output=True, text=True)
            if done.returncode != 0:
                raise BackupError(f"pg_dump failed: {done.stderr.strip()}")
        else:
            raise BackupError(f"no backup for the database engine {db['ENGINE']}")
        data = copy.read_bytes()
        files = stored_files()  # read after the copy: a superset of what the copy refers to
        manifest = {"engine": db["ENGINE"], "created_at": timezone.now().isoformat(), "file": copy.name,
                    "sha256": hashlib.sha256(data).hexdigest(), "bytes": len(data), "files": files,
                    "audit_head": head}  # an anchor of the audit chain, kept outside the database
        manifest["signature"] = _manifest_signature(manifest)
        with tarfile.open(fileobj=handle, mode="w:gz") as archive:
            archive.add(copy, arcname=copy.name)
            for name, digest in files.items():
                _add(archive, f"files/{name}", storage.read(name, digest))
            _add(archive, "manifest.json", json.dumps(manifest, indent=2).encode())
    return manifest


def _manifest_signature(manifest: dict) -> str:
    """HMAC of the manifest without its signature, with the current audit key: "key-id:hex"."""
    key_id = audit.current_key_id()
    return f"{key_id}:{audit.sign(_canonical(manifest), key_id)}"


def _canonical(manifest: dict) -> bytes:
    body = {key: value for key, value in manifest.items() if key != "signature"}
    return json.dumps(body, sort_keys=True, separators=(",", ":")).encode()


def _check_signature(manifest: dict) -> None:
    """Refuse a manifest that this laboratory's audit keys did not sign (edited and re-hashed, or foreign)."""
    key_id, _, digest = str(manifest.get("signature", "")).partition(":")
    keys = audit.audit_keys()
    if key_id not in keys:
        raise BackupError("the backup's manifest is not signed with a key of this laboratory (AUDIT_KEYS): refused")
    if not hmac.compare_digest(digest, audit.sign(_canonical(manifest), key_id)):
        raise BackupError("the backup's manifest does not match its signature: edited after it was written")


def _add(archive: tarfile.TarFile, name: str, content: bytes) -> None:
    info = tarfile.TarInfo(name)
    info.size = len(content)
    info.mtime = int(timezone.now().timestamp())
    archive.addfile(info, io.BytesIO(content))


def stored_files() -> dict[str, str]:
    """Every stored file the database refers to: its name and SHA-256 (received files, equipment certificates,
    calibrators' own certificates, issued PDFs and their DCCs)."""
    found = {name: digest for model in (CalibratorConfiguration, RTable, FiducialFile, EquipmentCertificate,
                                        Certificate)
             for name, digest in model.objects.order_by("pk").values_list("stored_as", "sha256")}
    found.update(CalibratorConfiguration.objects.exclude(certificate_stored_as="").order_by("pk")
                 .values_list("certificate_stored_as", "certificate_sha256"))
    found.update(Certificate.objects.exclude(dcc_stored_as="").order_by("pk")
                 .values_list("dcc_stored_as", "dcc_sha256"))  # the issued DCCs
    return found


def check_stored_files(referred: dict[str, str]) -> tuple[list[str], list[str]]:
    """Problems (a referred file missing or changed) and the unreferenced files of the storage.

    ``referred`` is what ``stored_files()`` gives."""
    problems = []
    for name, digest in referred.items():
        try:
            storage.read(name, digest)
        except storage.StoredFileDamaged as error:
            problems.append(str(error))
    unreferenced = sorted(set(storage.all_names()) - set(referred))
    return problems, unreferenced


def restore_backup(archive_path: Path, *, older: bool = False) -> dict:
    """Replace the database's contents with a backup's; the backup's manifest.

    A backup older than the lab as it is (its audit chain ends before the lab's) is refused unless ``older``:
    restoring it loses what came after, certificates numbered since included (the counter goes back)."""
    return _restore(tarfile.open(archive_path, "r:gz"), older=older)


def _restore(opened: tarfile.TarFile, *, older: bool) -> dict:
    db = _settings()
    with opened as archive, tempfile.TemporaryDirectory() as scratch:
        manifest = json.loads(archive.extractfile("manifest.json").read())
        _check_signature(manifest)
        for name in manifest.get("files", {}):  # signed, and still: only names of the storage's own shape
            try:
                storage.check_name(name)
            except ValueError as error:
                raise BackupError(f"the backup's manifest names a file outside the file storage: {error}") from None
        backup_head = audit.anchors_in(manifest.get("audit_head", "").encode())
        backup_id = backup_head[0][0] if backup_head else 0
        lab_id = audit.head()[0]
        if lab_id > backup_id and not older:
            raise BackupError(f"the backup ends at audit event {backup_id}, the laboratory is at event {lab_id}: it "
                              "is older than the lab, and restoring it would lose what came after (certificates "
                              "issued since included, and their numbers would be drawn again). Restore it with "
                              "--older if that is what you want.")
        if manifest["engine"] != db["ENGINE"]:
            raise BackupError(f"the backup is of {manifest['engine']}, the database is {db['ENGINE']}")
        archive.extract(manifest["file"], scratch, filter="data")
        copy = Path(scratch) / manifest["file"]
        if hashlib.sha256(copy.read_bytes()).hexdigest() != manifest["sha256"]:
            raise BackupError("the backup's database copy does not match its manifest: damaged")
        files = {}
        for name, digest in manifest.get("files", {}).items():
            member = archive.extractfile(f"files/{name}")
            content = member.read() if member else b""
            if hashlib.sha256(content).hexdigest() != digest:
                raise BackupError(f"the backup's file {name} does not match its manifest: damaged")
            files[name] = content
        for name, content in files.items():  # the same bytes under the same names: nothing overwritten
            storage.put(name, content, manifest["files"][name])
        connection.close()
        if db["ENGINE"] == SQLITE:
            source = sqlite3.connect(copy)
            target = sqlite3.connect(db["NAME"])
            with target:
                source.backup(target)
            source.close()
            target.close()
        else:
            done = subprocess.run(["pg_restore", "--clean", "--if-exists", "--no-owner", "--single-transaction",
                                   *_pg_arguments(db), "-d", db["NAME"], str(copy)],
                                  env=_pg_environment(db), capture_output=True, text=True)
            if done.returncode != 0:
                raise BackupError(f"pg_restore failed: {done.stderr.strip()}")
    return manifest
