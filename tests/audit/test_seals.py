"""An insider with the database but not the audit key changes the records themselves, not the events: an
issued certificate's row or snapshot, a stored file's hash (with the file), a password hash, a role, an
authorisation. Each is sealed in the audit chain, and verify_audit names the record (issue #23)."""

import datetime
import hashlib
from io import StringIO

import pytest
from django.contrib.auth.models import Group, User
from django.core.management import call_command
from django.db import connection

from accounts.models import Authorisation
from audit import seals
from audit.models import AuditEvent
from calibration.models import RTable
from reports.models import Certificate

# One issued certificate for the module: its tests tamper with rows inside their own savepoint, never
# with the stored files.
pytestmark = pytest.mark.usefixtures("certificate_world")


def run_verify():
    out, err = StringIO(), StringIO()
    try:
        call_command("verify_audit", stdout=out, stderr=err)
        return 0, out.getvalue() + err.getvalue()
    except SystemExit as exit_:
        return exit_.code, out.getvalue() + err.getvalue()


def sql(statement, params=()):
    with connection.cursor() as cursor:
        cursor.execute(statement, params)


def test_the_lab_as_the_application_left_it_verifies(issued):
    assert run_verify()[0] == 0
    assert AuditEvent.objects.filter(kind="seal", object_type="reports.certificate").exists()
    assert seals.check() == []


def test_an_issued_certificates_snapshot_edited_in_the_database_fails_verify_audit(issued):
    sql(f"UPDATE {Certificate._meta.db_table} SET snapshot = %s WHERE id = %s",
        ['{"camera": {"serial": "FORGED"}}', issued.pk])
    status, out = run_verify()
    assert status == 1 and f"certificate {issued.pk}: differs from its seal" in out and "snapshot" in out


def test_a_certificate_row_planted_without_the_application_has_no_seal(issued, table_owner):
    sql(f"UPDATE {Certificate._meta.db_table} SET signatory_role = %s WHERE id = %s", ["Director", issued.pk])
    assert "signatory_role" in run_verify()[1]
    AuditEvent.objects.filter(kind="seal", object_type="reports.certificate").delete()
    # (deleting events breaks the chain too; the seal check still names the record)
    assert f"certificate {issued.pk}: no seal in the audit log" in run_verify()[1]


def test_a_stored_file_replaced_with_its_hash_in_the_row_fails_verify_audit(issued):
    rtable = RTable.objects.order_by("pk").first()
    forged = b"bank,beta_nominal_deg,r_mm\nI,7.5,20.0\n"
    digest = hashlib.sha256(forged).hexdigest()
    sql(f"UPDATE {RTable._meta.db_table} SET sha256 = %s WHERE id = %s", [digest, rtable.pk])
    status, out = run_verify()
    assert status == 1 and f"r table {rtable.pk}: differs from its seal" in out and "sha256" in out


def test_a_planted_password_hash_fails_verify_audit(issued, people):
    signatory = people["signatory"]
    other = User(pk=signatory.pk)
    other.set_password("the insider's own")
    sql(f"UPDATE {User._meta.db_table} SET password = %s WHERE id = %s", [other.password, signatory.pk])
    status, out = run_verify()
    assert status == 1 and f"user {signatory.pk}: differs from its seal" in out and "credential" in out
    # a password changed through the application afterwards seals the new one, and the planted one stays found
    # (an outside tester's case: saving over a change made with SQL laundered it)
    signatory.refresh_from_db()
    signatory.set_password("a-new-passphrase-2026")
    signatory.save()
    status, out = run_verify()
    assert status == 1 and f"auth.user {signatory.pk}: its row differed from its seal" in out
    assert "in credential when the application saved it again" in out and "differs from its seal" not in out


def test_a_role_or_an_authorisation_given_in_the_database_fails_verify_audit(issued, people):
    tech = people["tech"]
    group = Group.objects.get_or_create(name="Signatory")[0]
    assert run_verify()[0] == 0
    sql(f"INSERT INTO {User.groups.through._meta.db_table} (user_id, group_id) VALUES (%s, %s)",
        [tech.pk, group.pk])
    status, out = run_verify()
    assert status == 1 and f"user {tech.pk}: differs from its seal" in out and "roles" in out
    sql(f"DELETE FROM {User.groups.through._meta.db_table} WHERE user_id = %s AND group_id = %s",
        [tech.pk, group.pk])
    assert run_verify()[0] == 0
    sql(f"INSERT INTO {Authorisation._meta.db_table} (user_id, work, valid_from, granted_at, awaiting_confirmation) "
        "VALUES (%s, %s, %s, %s, %s)", [tech.pk, "sign", datetime.date(2026, 1, 1), datetime.datetime(2026, 1, 1),
                                        False])
    status, out = run_verify()
    assert status == 1 and "authorisation" in out and "no seal in the audit log" in out


def test_roles_given_through_the_application_are_sealed(people):
    tech = people["tech"]
    tech.groups.add(Group.objects.get_or_create(name="Auditor")[0])
    latest = AuditEvent.objects.filter(kind="seal", object_type="auth.user", object_id=str(tech.pk)).last()
    assert "Auditor" in latest.data["facts"]["roles"]
    assert "password" not in str(latest.data) and tech.password not in str(latest.data)
    assert seals.check() == []


@pytest.mark.django_db
def test_a_seal_is_not_repeated_when_nothing_it_holds_changed(people):
    tech = people["tech"]
    count = AuditEvent.objects.filter(kind="seal").count()
    tech.save()  # nothing sealed changed
    tech.last_login = datetime.datetime(2026, 12, 17, tzinfo=datetime.UTC)
    tech.save(update_fields=["last_login"])
    assert AuditEvent.objects.filter(kind="seal").count() == count
