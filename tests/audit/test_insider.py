"""An insider with the database (but not the audit key) cannot rewrite the audit log or a backup:
edit, delete, truncate, re-chain with the public hash, re-hash a manifest (issue 12, item 5)."""

from io import StringIO

import pytest
from django.core.management import call_command
from django.db import connection

from audit import log as audit
from audit.models import AuditChain, AuditEvent

# tests/audit/conftest.py; and one issued certificate for the module: its tests edit the log inside their own
# savepoint (the backups, which commit, are tests/audit/test_insider_backups.py)
pytestmark = pytest.mark.usefixtures("table_owner", "certificate_world")


def run_verify(*args):
    out, err = StringIO(), StringIO()
    try:
        call_command("verify_audit", *args, stdout=out, stderr=err)
        return 0, out.getvalue() + err.getvalue()
    except SystemExit as exit_:
        return exit_.code, out.getvalue() + err.getvalue()


def truncate_from(event_id):
    """What an insider with the database can do: delete the newest events from ``event_id`` on and move the
    chain's head to the survivor, so that the log ends cleanly."""
    with connection.cursor() as cursor:
        cursor.execute(f"DELETE FROM {AuditEvent._meta.db_table} WHERE id >= %s", [event_id])
    survivor = AuditEvent.objects.order_by("-id").first()
    AuditChain.objects.filter(pk=1).update(last_id=survivor.id, last_hash=survivor.hash)


def rechain_with_the_public_hash(from_id=1):
    """What an insider can do: recompute every hash from ``from_id`` on with the project's own
    code, without the key (plain SHA-256), and move the head."""
    previous = AuditEvent.objects.get(id=from_id - 1).hash if from_id > 1 else audit.GENESIS
    for event in AuditEvent.objects.filter(id__gte=from_id).order_by("id"):
        digest = audit.content_hash(event_id=event.id, created_at=event.created_at, kind=event.kind,
                                    username=event.username, object_type=event.object_type,
                                    object_id=event.object_id, data=event.data, previous_hash=previous)
        AuditEvent.objects.filter(id=event.id).update(previous_hash=previous, hash=digest, key_id="")
        previous = digest
    last = AuditEvent.objects.order_by("-id").first()
    AuditChain.objects.filter(pk=1).update(last_id=last.id if last else 0, last_hash=previous)


def anchor_file(tmp_path, certificate):
    path = tmp_path / "certificate.pdf"
    path.write_bytes(bytes(certificate.pdf))
    return str(path)


def test_events_are_keyed_and_the_issued_pdf_carries_an_anchor(issued, tmp_path):
    assert set(AuditEvent.objects.values_list("key_id", flat=True)) == {audit.current_key_id()}
    anchors = audit.anchors_in(bytes(issued.pdf))
    assert len(anchors) == 1 and anchors[0][0] > 0
    status, out = run_verify("--anchor", anchor_file(tmp_path, issued))
    assert status == 0 and "2 anchor(s) held" in out  # the one given, and the same PDF found in the storage


def test_an_edited_event_re_chained_with_the_public_hash_is_caught(issued):
    AuditEvent.objects.filter(id=2).update(username="mallory")
    rechain_with_the_public_hash(from_id=2)
    status, out = run_verify()
    assert status == 1 and "event 2: its hash is not keyed" in out


def test_a_re_chain_that_keeps_the_key_id_is_caught_by_the_hmac_itself(issued):
    """The insider leaves ``key_id`` as it was, so the unkeyed rule does not apply: only the HMAC, which they
    cannot compute without the key, catches the rewritten event (with sign() a plain SHA-256 this fails)."""
    AuditEvent.objects.filter(id=2).update(username="mallory")
    rechain_with_the_public_hash(from_id=2)
    AuditEvent.objects.update(key_id=audit.current_key_id())
    status, out = run_verify()
    assert status == 1 and "event 2: its content does not match its hash" in out
    assert "its hash is not keyed" not in out


def test_the_whole_log_rewritten_without_the_key_is_caught(issued):
    rechain_with_the_public_hash(from_id=1)
    status, out = run_verify()
    assert status == 1 and "event 1: its hash is not keyed" in out


def test_deleting_the_newest_events_and_moving_the_head_is_caught_by_an_anchor(issued, tmp_path):
    newest = AuditEvent.objects.order_by("-id").first().id
    anchor = anchor_file(tmp_path, issued)  # the PDF holds the head just before its issue event
    anchored = audit.anchors_in(bytes(issued.pdf))[0][0]
    truncate_from(anchored)
    # verify_audit finds the issued PDF's anchor in the file storage itself: no --anchor needed
    status, out = run_verify()
    assert status == 1 and f"anchor: event {anchored} is recorded outside the database" in out
    assert f"Newest anchor found outside the database: event {anchored} (the issued PDF certificates/" in out
    status, out = run_verify("--anchor", anchor)
    assert status == 1 and f"anchor: event {anchored} is recorded outside the database" in out
    assert anchored <= newest


def test_deleting_every_event_is_caught_without_being_told_where_to_look(issued):
    assert run_verify()[0] == 0
    AuditEvent.objects.all().delete()
    AuditChain.objects.all().delete()
    status, out = run_verify()
    assert status == 1 and "is recorded outside the database but no longer in the chain" in out
    assert "intact" not in out


def test_keys_rotate_and_old_events_still_verify(issued, settings):
    old = settings.AUDIT_KEYS
    settings.AUDIT_KEYS = "k2:" + "n" * 40 + "," + old
    audit.record(AuditEvent.Kind.RECORD, username="tech", data={"note": "after rotation"})
    assert AuditEvent.objects.order_by("-id").first().key_id == "k2"
    assert run_verify()[0] == 0
    settings.AUDIT_KEYS = "k2:" + "n" * 40  # the old key dropped: its events can no longer be checked
    status, out = run_verify()
    assert status == 1 and "which this server does not hold" in out
