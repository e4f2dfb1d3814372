"""The audit chain, its keys and its anchors, each rule held by a test that fails when the rule is broken (the
mutants of audit/log.py, audit/keys.py and verify_audit's core that the other tests let through:
scripts/mutate.py).

Events are appended with ``audit.record`` (what the application calls); the insider of these tests edits the
table with SQL, the guard lifted (tests/audit/conftest.py); ``verify`` and ``anchors_in`` are what
``verify_audit`` runs."""

import hashlib
import hmac
import io
import json
import os
import tarfile
import time
import zlib

import pytest
from django.core.exceptions import ImproperlyConfigured
from django.core.files.base import ContentFile
from django.core.files.storage import FileSystemStorage, storages
from django.db import connection

from audit import log as audit
from audit.keys import parse_audit_keys
from audit.models import AuditChain, AuditEvent
from tests.audit.test_insider import run_verify

KEY_A, KEY_B = "a" * 32, "b" * 40


# -- the keys -----------------------------------------------------------------------------------------------

def test_keys_are_read_in_order_the_first_signing():
    keys = parse_audit_keys(f"k1:{KEY_A}, k2:{KEY_B}")
    assert list(keys) == ["k1", "k2"] and keys == {"k1": KEY_A.encode(), "k2": KEY_B.encode()}


@pytest.mark.parametrize(("text", "said"), [
    (f"k1:{'s' * 31}", "AUDIT_KEYS entry 1 (k1): the secret has 31 bytes; at least 32 are needed"),
    (f"k1:{KEY_A},k1:{KEY_B}", "AUDIT_KEYS entry 2: the id 'k1' is used twice"),
    (f"k1:{KEY_A},k2", "AUDIT_KEYS entry 2 is not id:secret"),
    (f":{KEY_A}", "AUDIT_KEYS entry 1 is not id:secret"),
    (f"k 1:{KEY_A}", "AUDIT_KEYS entry 1 is not id:secret"),
])
def test_a_malformed_list_is_refused_whole_with_its_entry(text, said):
    with pytest.raises(ImproperlyConfigured) as error:
        parse_audit_keys(text)
    assert str(error.value).startswith(said)


def test_a_secret_of_32_bytes_is_enough():
    assert parse_audit_keys(f"k1:{KEY_A}") == {"k1": KEY_A.encode()}
    assert parse_audit_keys("k1:" + "é" * 16) == {"k1": ("é" * 16).encode()}  # bytes, not characters


# -- the hashes ---------------------------------------------------------------------------------------------

def test_an_event_is_signed_with_the_key_it_names(settings):
    settings.AUDIT_KEYS = f"k1:{KEY_A},k2:{KEY_B}"
    assert audit.current_key_id() == "k1"
    assert audit.sign(b"x") == hmac.new(KEY_A.encode(), b"x", hashlib.sha256).hexdigest()
    assert audit.sign(b"x", "k2") == hmac.new(KEY_B.encode(), b"x", hashlib.sha256).hexdigest()


def test_an_unkeyed_hash_is_plain_sha256_of_the_canonical_event(settings):
    import datetime

    when = datetime.datetime(2026, 1, 2, tzinfo=datetime.UTC)
    fields = {"event_id": 1, "created_at": when, "kind": "k", "username": "u", "object_type": "t", "object_id": 5,
              "data": {"b": 1, "a": "é"}, "previous_hash": audit.GENESIS}
    canonical = json.dumps({"id": 1, "created_at": when.isoformat(), "kind": "k", "username": "u", "object_type": "t",
                            "object_id": "5", "data": {"b": 1, "a": "é"}, "previous": audit.GENESIS},
                           sort_keys=True, separators=(",", ":"), ensure_ascii=False).encode()
    assert audit.content_hash(**fields) == hashlib.sha256(canonical).hexdigest()
    settings.AUDIT_KEYS = f"k1:{KEY_A}"
    assert audit.content_hash(**fields, key_id="k1") == hmac.new(KEY_A.encode(), canonical, hashlib.sha256).hexdigest()


# -- the chain ----------------------------------------------------------------------------------------------

@pytest.fixture
def chain(db, technician):
    """Three events of one user, after those the fixtures wrote."""
    return [audit.record("test", user=technician, obj=technician, data={"n": n}) for n in range(3)]


def test_no_chain_yet_is_the_genesis(db):
    AuditChain.objects.all().delete()
    assert audit.head() == (0, audit.GENESIS) and audit.anchor_text() == f"audit-head 0 {audit.GENESIS}"


def test_each_event_follows_the_last_and_moves_the_head(chain, technician):
    first, second, third = chain
    assert (second.id, third.id) == (first.id + 1, first.id + 2)
    assert second.previous_hash == first.hash and third.previous_hash == second.hash
    assert audit.head() == (third.id, third.hash)
    assert audit.anchor_text() == f"audit-head {third.id} {third.hash}"
    assert (first.username, first.object_type, first.object_id, first.data) == (
        technician.username, "auth.user", str(technician.pk), {"n": 0})
    stored = AuditEvent.objects.get(id=third.id)
    assert stored.hash == audit.content_hash(event_id=stored.id, created_at=stored.created_at, kind="test",
                                             username=stored.username, object_type="auth.user",
                                             object_id=stored.object_id, data={"n": 2},
                                             previous_hash=second.hash, key_id=stored.key_id)
    anonymous = audit.record("test", username="", data=None)
    assert (anonymous.username, anonymous.object_type, anonymous.object_id, anonymous.data) == ("", "", "", {})
    assert audit.verify() == []


def test_the_first_event_follows_the_genesis(db):
    AuditChain.objects.all().delete()
    with connection.cursor() as cursor:
        from audit import append_only as guard

        guard.lift(cursor.execute, connection.vendor)
        cursor.execute(f"DELETE FROM {AuditEvent._meta.db_table}")
        guard.guard(cursor.execute, connection.vendor)
    event = audit.record("test")
    assert (event.id, event.previous_hash) == (1, audit.GENESIS) and audit.verify() == []


def edit(event_id, **values):
    AuditEvent.objects.filter(id=event_id).update(**values)


def test_an_event_of_a_key_this_server_lacks_is_named_and_the_walk_goes_on(chain, table_owner, settings):
    first, second, third = chain
    edit(second.id, key_id="gone")
    assert audit.verify() == [f"event {second.id}: made with key 'gone', which this server does not hold"]
    edit(second.id, key_id="")
    assert audit.verify() == [f"event {second.id}: its hash is not keyed (rewritten without the audit key?)",
                              f"event {second.id}: its content does not match its hash (changed after it was written)"]
    settings.AUDIT_UNKEYED_UNTIL = second.id  # events up to this one were written before keyed hashes
    assert audit.verify() == [f"event {second.id}: its content does not match its hash (changed after it was written)"]


def test_a_gap_a_broken_link_and_a_moved_head_are_each_named(chain, table_owner):
    first, second, third = chain
    AuditEvent.objects.filter(id=second.id).delete()
    assert audit.verify() == [f"event {third.id}: events {second.id} to {second.id} are missing",
                              f"event {third.id}: its previous hash does not match event {first.id}"]
    AuditChain.objects.filter(pk=1).update(last_id=third.id + 2)
    assert audit.verify()[-1] == f"the chain ends at event {third.id}, but event {third.id + 2} was the last written"
    AuditChain.objects.filter(pk=1).update(last_id=third.id, last_hash="f" * 64)
    assert audit.verify()[-1] == f"the chain ends at event {third.id}, but event {third.id} was the last written"


def test_anchors_must_still_be_in_the_chain_with_their_hash(chain, table_owner):
    first, second, third = chain
    assert audit.verify([(0, "anything"), (first.id, first.hash), (third.id, third.hash)]) == []
    assert audit.verify([(third.id + 1, third.hash)]) == [
        f"anchor: event {third.id + 1} is recorded outside the database but no longer in the chain"]
    assert audit.verify([(second.id, first.hash)]) == [
        f"anchor: event {second.id} has another hash than the one recorded outside the database"]
    # the head of an empty log (a backup made before the first event) anchors nothing, and the next is checked
    assert audit.verify([(0, audit.GENESIS), (third.id + 1, third.hash)]) == [
        f"anchor: event {third.id + 1} is recorded outside the database but no longer in the chain"]
    edit(second.id, key_id="gone")  # an event this server cannot check holds no anchor
    assert audit.verify([(second.id, second.hash)])[-1] == (
        f"anchor: event {second.id} is recorded outside the database but no longer in the chain")


# -- anchors in files ---------------------------------------------------------------------------------------

HEAD_A, HEAD_B = "a" * 64, "b" * 64


def test_anchors_are_found_in_text_once_each_in_order():
    text = f"audit-head 12 {HEAD_B}\nx audit-head 3 {HEAD_A} audit-head 12 {HEAD_B}".encode()
    assert audit.anchors_in(text) == [(3, HEAD_A), (12, HEAD_B)]
    assert audit.anchors_in(f"audit-head 3 {HEAD_A[:63]}".encode()) == []


def pdf_with(*streams: bytes) -> bytes:
    return b"%PDF-1.7\n" + b"".join(b"1 0 obj\n<<>>\nstream\n" + s + b"\nendstream\n" for s in streams)


def test_anchors_are_found_in_a_pdfs_compressed_streams_and_a_bad_one_is_passed(db):
    anchor = f"audit-head 7 {HEAD_A}".encode()
    assert audit.anchors_in(pdf_with(b"not zlib", zlib.compress(anchor))) == [(7, HEAD_A)]
    assert audit.anchors_in(b"%PDX" + pdf_with(zlib.compress(anchor))[4:]) == []  # not a PDF: not inflated
    crlf = b"%PDF-1.7\nstream\r\n" + zlib.compress(anchor) + b"\r\nendstream"
    assert audit.anchors_in(crlf) == [(7, HEAD_A)]


def test_a_stream_is_inflated_up_to_16_mib():
    anchor = f"audit-head 7 {HEAD_A}".encode()
    limit = 16 * 1024 * 1024
    within = zlib.compress(b" " * (limit - len(anchor)) + anchor)
    beyond = zlib.compress(b" " * (limit - len(anchor) + 1) + anchor)
    assert audit.anchors_in(pdf_with(within)) == [(7, HEAD_A)]
    assert audit.anchors_in(pdf_with(beyond)) == []


# -- verify_audit: the anchors it finds outside the database ------------------------------------------------

# verify_audit as cron runs it: its exit status and what it wrote
run_verify_audit = run_verify


@pytest.fixture
def truncated(chain, table_owner):
    """The chain cut as an insider would cut it: its two newest events deleted and the head moved back to the
    first, so that only anchors kept outside the database remember them. Their anchor lines, newest first."""
    first, second, third = chain
    assert run_verify_audit()[0] == 0  # intact before the cut
    AuditEvent.objects.filter(id__in=(second.id, third.id)).delete()
    AuditChain.objects.filter(pk=1).update(last_id=first.id, last_hash=first.hash)
    return f"audit-head {third.id} {third.hash}", f"audit-head {second.id} {second.hash}", first


def missing(anchor: str) -> str:
    return f"anchor: event {anchor.split()[1]} is recorded outside the database but no longer in the chain"


def stored_pdf(name: str, text: str, age_s: float) -> str:
    """A file in the storage's certificates folder, last written ``age_s`` seconds ago."""
    storage = storages["default"]
    saved = storage.save(f"certificates/{name}", ContentFile(text.encode()))
    when = time.time() - age_s
    os.utime(storage.path(saved), (when, when))
    return saved


def a_backup(folder, name: str, manifest: dict | None, age_s: float, *, cut_at: int | None = None):
    """A .tar.gz in the backup folder, last written ``age_s`` seconds ago: its manifest (none when None), and
    when ``cut_at`` only its first bytes (a backup still being written, or cut short by a full disk)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    with tarfile.open(path, "w:gz") as archive:
        payload = os.urandom(64 * 1024)  # the database copy, which comes first
        info = tarfile.TarInfo("database.sqlite3")
        info.size = len(payload)
        archive.addfile(info, io.BytesIO(payload))
        if manifest is not None:
            content = json.dumps(manifest).encode()
            info = tarfile.TarInfo("manifest.json")
            info.size = len(content)
            archive.addfile(info, io.BytesIO(content))
    if cut_at is not None:
        path.write_bytes(path.read_bytes()[:cut_at])
    when = time.time() - age_s
    os.utime(path, (when, when))
    return path


def test_the_newest_20_issued_pdfs_are_read_for_anchors_not_the_oldest(truncated):
    newest, older, first = truncated
    for n in range(20):
        stored_pdf(f"kept-{n}.pdf", f"audit-head {first.id} {first.hash}", age_s=100 + n)
    stored_pdf("oldest.pdf", older, age_s=1000)  # the 21st: beyond the 20 read
    stored_pdf("newest.pdf", newest, age_s=1)
    status, out = run_verify_audit()
    assert status == 1 and missing(newest) in out and missing(older) not in out
    assert f"Newest anchor found outside the database: event {newest.split()[1]} (the issued PDF " \
           "certificates/newest.pdf)." in out


def test_the_newest_20_backups_are_read_for_anchors_not_the_oldest(truncated, settings, tmp_path):
    newest, older, first = truncated
    settings.BACKUP_DIR = tmp_path / "backups"
    for n in range(20):
        a_backup(settings.BACKUP_DIR, f"lab-kept-{n}.tar.gz", {"audit_head": f"audit-head {first.id} {first.hash}"},
                 age_s=100 + n)
    a_backup(settings.BACKUP_DIR, "lab-oldest.tar.gz", {"audit_head": older}, age_s=1000)
    a_backup(settings.BACKUP_DIR, "lab-newest.tar.gz", {"audit_head": newest}, age_s=1)
    status, out = run_verify_audit()
    assert status == 1 and missing(newest) in out and missing(older) not in out
    assert f"event {newest.split()[1]} (the backup lab-newest.tar.gz)." in out


class RefusingStorage(FileSystemStorage):
    """A storage that refuses to open one file (an object store's access denied)."""

    def _open(self, name, mode="rb"):
        if "refused" in name:
            raise PermissionError(f"access to {name} denied")
        return super()._open(name, mode)


class TimelessStorage(FileSystemStorage):
    """A storage that keeps no modification times (Django's Storage.get_modified_time unimplemented)."""

    def get_modified_time(self, name):
        raise NotImplementedError("this storage keeps no times")


def test_an_issued_pdf_the_storage_refuses_to_open_is_passed_over_and_the_older_ones_still_read(truncated,
                                                                                               settings):
    newest, older, first = truncated
    settings.STORAGES = {**settings.STORAGES, "default": {"BACKEND": f"{__name__}.RefusingStorage"}}
    stored_pdf("refused.pdf", f"audit-head {first.id} {first.hash}", age_s=1)
    stored_pdf("older.pdf", newest, age_s=100)
    status, out = run_verify_audit()
    assert status == 1 and missing(newest) in out


def test_every_pdf_is_read_from_a_storage_that_keeps_no_times(truncated, settings):
    newest, older, first = truncated
    settings.STORAGES = {**settings.STORAGES, "default": {"BACKEND": f"{__name__}.TimelessStorage"}}
    for n in range(25):
        stored_pdf(f"kept-{n}.pdf", f"audit-head {first.id} {first.hash}", age_s=0)
    stored_pdf("cut.pdf", newest, age_s=0)
    status, out = run_verify_audit()
    assert status == 1 and missing(newest) in out


def test_a_damaged_or_unfinished_backup_is_passed_over_and_the_older_ones_still_read(truncated, settings,
                                                                                     tmp_path):
    newest, older, first = truncated
    settings.BACKUP_DIR = folder = tmp_path / "backups"
    (folder / "lab-a-folder.tar.gz").mkdir(parents=True)  # not a file: reading it is an OSError
    a_backup(folder, "lab-no-manifest.tar.gz", None, age_s=10)  # no manifest: a KeyError
    a_backup(folder, "lab-being-written.tar.gz", {"audit_head": older}, age_s=5, cut_at=2000)  # an EOFError
    a_backup(folder, "lab-good.tar.gz", {"audit_head": newest}, age_s=100)
    os.utime(folder / "lab-a-folder.tar.gz", (time.time(), time.time()))  # the newest of all
    status, out = run_verify_audit()
    assert status == 1 and missing(newest) in out and missing(older) not in out
    assert "Traceback" not in out


def test_an_anchor_file_that_holds_no_anchor_stops_with_status_2(chain, tmp_path):
    empty = tmp_path / "notes.txt"
    empty.write_text("no head of the chain here\n")
    status, out = run_verify_audit("--anchor", str(empty))
    assert status == 2 and out.strip() == f"{empty}: holds no 'audit-head ID HASH' anchor"
