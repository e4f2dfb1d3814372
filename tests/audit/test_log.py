"""The hash-chained event log: events are written for what staff and customers do,
and any edit or deletion of a row is caught by ``verify_audit``."""

from io import StringIO

import pytest
from django.core.management import call_command
from django.db import connection
from django.test import Client
from django.urls import reverse

from audit.models import AuditEvent
from calibration import services
from tests.factories import PASSWORD


def kinds():
    """The kinds of the events in order, without the seals that records' saves append (tests/audit/test_seals.py)
    and the test accounts' passwords being set."""
    return list(AuditEvent.objects.exclude(kind__in=("seal", "password")).order_by("id")
                .values_list("kind", flat=True))


def run_verify():
    out, err = StringIO(), StringIO()
    try:
        call_command("verify_audit", stdout=out, stderr=err)
        return 0, out.getvalue(), err.getvalue()
    except SystemExit as exit_:
        return exit_.code, out.getvalue(), err.getvalue()


def test_uploads_reductions_and_logins_are_logged(plate, seed_files, technician):
    # the records behind the plate: calibrator, its configuration, customer, camera, calibration, plate
    assert kinds() == ["record", "configuration", "record", "record", "record", "record"]
    services.rtables_upload(plate=plate, files=seed_files, user=technician)
    assert kinds()[6:] == ["upload", "upload", "reduction"]
    upload = AuditEvent.objects.filter(kind="upload").first()
    assert upload.username == "tech" and upload.data["file"] == "I-II.csv" and len(upload.data["sha256"]) == 64
    client = Client()
    login = reverse("login")
    assert client.post(login, {"username": "tech", "password": "wrong"}).status_code == 200
    assert client.post(login, {"username": "tech", "password": PASSWORD}).status_code == 302
    assert kinds()[-2:] == ["login_failed", "login"]
    assert run_verify()[0] == 0


def test_a_rejected_upload_leaves_no_event(plate, seed_files):
    before = AuditEvent.objects.count()
    with pytest.raises(services.UploadRejected):
        services.rtables_upload(plate=plate, files=[services.UploadedFile("x.csv", b"")])
    assert AuditEvent.objects.count() == before


def test_the_chain_is_intact_and_names_the_first_broken_link(plate, seed_files, technician, table_owner):
    services.rtables_upload(plate=plate, files=seed_files, user=technician)
    status, out, _ = run_verify()
    assert status == 0 and f"intact: {AuditEvent.objects.count()} events" in out
    table = AuditEvent._meta.db_table
    with connection.cursor() as cursor:
        cursor.execute(f"UPDATE {table} SET username = %s WHERE id = %s", ["mallory", 2])
    status, _, err = run_verify()
    assert status == 1
    assert err.splitlines()[0] == "event 2: its content does not match its hash (changed after it was written)"


def test_a_deleted_event_is_caught(plate, seed_files, technician, table_owner):
    services.rtables_upload(plate=plate, files=seed_files, user=technician)
    table = AuditEvent._meta.db_table
    with connection.cursor() as cursor:
        cursor.execute(f"DELETE FROM {table} WHERE id = %s", [3])
    status, _, err = run_verify()
    assert status == 1
    assert err.splitlines()[0] == "event 4: events 3 to 3 are missing"


def test_deleting_the_last_event_is_caught_too(plate, seed_files, technician, table_owner):
    services.rtables_upload(plate=plate, files=seed_files, user=technician)
    with connection.cursor() as cursor:
        last = AuditEvent.objects.order_by("-id").first().id
        cursor.execute(f"DELETE FROM {AuditEvent._meta.db_table} WHERE id = %s", [last])
    status, _, err = run_verify()
    assert status == 1 and f"the chain ends at event {last - 1}, but event {last} was the last written" in err


def test_the_applications_connection_cannot_change_an_audit_event(plate, seed_files, technician):
    """The database's own guard (audit/append_only.py): an UPDATE and a DELETE of an event are refused on both
    engines (on SQLite by triggers, since issue #29, 6: the tail after the newest anchor is not cut off)."""
    from django.db import DatabaseError, transaction

    services.rtables_upload(plate=plate, files=seed_files, user=technician)
    table = AuditEvent._meta.db_table
    before = AuditEvent.objects.get(id=2).username
    newest = AuditEvent.objects.order_by("-id").first().id
    columns = "id, created_at, kind, username, object_type, object_id, data, previous_hash, hash, key_id"
    rewritten = columns.replace("username", "'mallory'")
    statements = [f"UPDATE {table} SET username = 'mallory' WHERE id = 2", f"DELETE FROM {table} WHERE id = 2",
                  f"DELETE FROM {table} WHERE id >= {newest}", f"DELETE FROM {table}",
                  # an event rewritten in place by an insert that replaces it (an outside tester's case)
                  (f"INSERT OR REPLACE INTO {table} ({columns}) SELECT {rewritten} FROM {table} WHERE id = 2"
                   if connection.vendor == "sqlite" else
                   f"INSERT INTO {table} ({columns}) SELECT {rewritten} FROM {table} WHERE id = 2 "
                   "ON CONFLICT (id) DO UPDATE SET username = 'mallory'")]
    for statement in statements:
        with pytest.raises(DatabaseError, match="append-only|permission denied"), transaction.atomic():
            with connection.cursor() as cursor:
                cursor.execute(statement)
    assert AuditEvent.objects.get(id=2).username == before != "mallory"
    assert AuditEvent.objects.order_by("-id").first().id == newest
    assert run_verify()[0] == 0


def test_every_change_to_a_record_keeps_who_when_and_before_and_after(client, technician, plate):


    customer = plate.calibration.camera.customer
    client.force_login(technician)
    client.post(reverse("calibration:customer-edit", args=[customer.pk]),
                {"name": customer.name, "address": "New road 2", "contact": "new@example.org"})
    newest, older = customer.history.order_by("-history_id")[:2]
    assert newest.history_user == technician and newest.history_type == "~"
    changes = {c.field: (c.old, c.new) for c in newest.diff_against(older).changes}
    assert changes == {"address": ("", "New road 2"), "contact": ("", "new@example.org")}


def test_superseding_an_rtable_is_in_its_history_and_its_bytes_stay(plate, seed_files, technician):
    from calibration.models import RTable

    services.rtables_upload(plate=plate, files=seed_files, user=technician)
    again = services.UploadedFile("I-II.csv", seed_files[0].content + b"\n")  # other bytes: a new file
    services.rtables_upload(plate=plate, files=[again], user=technician)
    old = RTable.objects.filter(diameter="I-II").order_by("id").first()
    assert bytes(old.content) == seed_files[0].content
    assert [h.history_type for h in old.history.order_by("history_id")] == ["+", "~"]
    assert old.history.order_by("history_id").last().superseded_at is not None


def test_role_changes_are_in_the_history_of_the_account(technician):
    from django.contrib.auth.models import Group

    technician.groups.add(Group.objects.get_or_create(name="Signatory")[0])
    history = technician.history.order_by("history_id")
    assert history.count() >= 2
    latest_groups = set(history.last().groups.values_list("group__name", flat=True))
    assert latest_groups == {"Technician", "Signatory"}
    assert not hasattr(history.last(), "password")
