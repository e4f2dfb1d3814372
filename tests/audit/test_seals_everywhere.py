"""An insider with SQL but no key (issue #29, 6): what the workflow and the certificate rest on is sealed,
every field of it, and ``verify_audit`` names a record changed, or deleted, outside the application."""

import datetime

import pytest
from django.db.models import F

from accounts import services as staff
from accounts.models import Authorisation
from audit import log as audit_log
from audit import seals
from calibration.models import Calibration, ModelCheckDecision
from reports.models import CustomerMembership, WorkflowEvent
from tests.audit.test_insider import run_verify
from tests.factories import CUSTOMER, make_user

# One issued certificate for the module: its tests change its records with SQL inside their own savepoint (a
# calibration still in progress: tests/audit/test_seals_in_progress.py).
pytestmark = pytest.mark.usefixtures("certificate_world")


def test_a_seal_holds_every_field_but_those_it_says_it_leaves_out():
    """Derived from the model: a field left out of a seal must be named here, with its reason in SEALED."""
    assert {label: left_out for label, left_out in seals.SEALED.items() if left_out} == {
        "auth.user": ("password", "last_login"),  # the hash sealed as its HMAC; the time of each login
        "calibration.reduction": ("result",), "calibration.certifiedevaluation": ("inputs", "result")}  # digests
    for label in seals.SEALED:
        model = audit_log.model_of(label)  # where it lives now (a moved model keeps its name in the log)
        fields = {f.attname for f in model._meta.concrete_fields if not f.primary_key} - set(seals.SEALED[label])
        assert fields <= set(seals.sealed_fields(model)), label
    for required in ("calibration.historicalcalibration", "calibration.historicalspecification",
                     "calibration.calibration", "reports.workflowevent", "calibration.modelcheckdecision",
                     "reports.customermembership", "calibration.specification", "calibration.equipment",
                     "calibration.camera", "calibration.customer", "calibration.plate", "calibration.reduction",
                     "calibration.certifiedevaluation"):
        assert required in seals.SEALED, required


def test_the_honest_lab_verifies(issued):
    status, out = run_verify()
    assert status == 0, out


@pytest.mark.parametrize("insider", [
    "issued calibration set back to accepted", "decision's cause edited", "workflow comment edited",
    "authorisation deleted",
    "customer user moved", "signatory changed", "evaluation forged", "reduction's orientation flipped",
    "collimator angle edited", "camera serial edited", "editor erased from history", "history row deleted",
    "calibrator serial edited", "measured r edited"])
def test_what_an_insider_changes_with_sql_alone_is_named(issued, people, insider):
    calibration = issued.calibration
    if insider == "issued calibration set back to accepted":  # a draft set to accepted: test_seals_in_progress.py
        Calibration.objects.filter(pk=calibration.pk).update(status="accepted")
        expected = f"calibration {calibration.pk}: differs from its seal"
    elif insider == "decision's cause edited":
        decision = ModelCheckDecision.objects.filter(calibration=calibration).first()
        ModelCheckDecision.objects.filter(pk=decision.pk).update(cause="nothing to see")
        expected = "cause"
    elif insider == "workflow comment edited":
        event = WorkflowEvent.objects.filter(calibration=calibration).first()
        WorkflowEvent.objects.filter(pk=event.pk).update(comment="all fine")
        expected = "in comment"
    elif insider == "authorisation deleted":
        granted = Authorisation.objects.filter(user=people["signatory"]).first()
        Authorisation.objects.filter(pk=granted.pk).delete()
        expected = f"authorisation {granted.pk}: sealed"
    elif insider == "customer user moved":
        from calibration.models import Customer

        other = Customer.objects.create(name="Elsewhere Ltd")
        user = make_user("client", CUSTOMER)
        membership = CustomerMembership.objects.create(user=user, customer=issued.calibration.camera.customer)
        CustomerMembership.objects.filter(pk=membership.pk).update(customer=other)
        expected = "in customer_id"
    elif insider == "signatory changed":
        from reports.models import Certificate

        Certificate.objects.filter(pk=issued.pk).update(signatory=people["reviewer"])
        expected = "in signatory_id"
    elif insider == "evaluation forged":
        from calibration.models import CertifiedEvaluation

        evaluation = CertifiedEvaluation.objects.get(pk=issued.certified_id)
        forged = {**evaluation.result, "cfl_mm": {**evaluation.result["cfl_mm"], "value": 150.0}}
        CertifiedEvaluation.objects.filter(pk=evaluation.pk).update(result=forged)
        expected = "in result_sha256"
    elif insider == "reduction's orientation flipped":
        from calibration.models import Reduction

        Reduction.objects.filter(plate__calibration=calibration).update(orientation_deg=90.0)
        expected = "in orientation_deg"
    elif insider == "collimator angle edited":
        from equipment.models import Collimator

        collimator = Collimator.objects.filter(configuration=calibration.configuration).first()
        Collimator.objects.filter(pk=collimator.pk).update(beta_deg=collimator.beta_deg + 0.001)
        expected = "in collimators_sha256"
    elif insider == "editor erased from history":  # who contributed rests on the history (an outside tester)
        Calibration.history.filter(id=calibration.pk).update(history_user=None)
        expected = "in history_user_id"
    elif insider == "calibrator serial edited":  # the certificate's snapshot prints it (an outside tester)
        from equipment.models import Calibrator

        Calibrator.objects.filter(pk=calibration.configuration.calibrator_id).update(serial="FORGED-99")
        expected = "in serial"
    elif insider == "measured r edited":  # a revision copies the measurements (an outside tester)
        from calibration.models import Measurement

        Measurement.objects.filter(rtable__plate__calibration=calibration).update(r_mm=F("r_mm") + 0.5)
        expected = "in measurements_sha256"
    elif insider == "history row deleted":
        row = Authorisation.history.order_by("history_id").first()
        Authorisation.history.filter(history_id=row.history_id).delete()
        expected = f"historical authorisation {row.history_id}: sealed"
    else:
        from calibration.models import Camera

        Camera.objects.filter(pk=calibration.camera_id).update(serial="OTHER-9")
        expected = "in serial"
    status, out = run_verify()
    assert status != 0 and expected in out, out


def test_a_change_made_with_sql_stays_found_after_the_application_saves_the_record_again(issued, people):
    """An outside tester's case: a superuser flag, a cut invitation line and a forged confirmation, each made
    with SQL and then saved over by ordinary use of the application (a password change, a title edited, the
    grant revoked), read "intact" afterwards. Each is now kept in the seal of the save and named."""
    from django.contrib.auth.models import User

    from accounts.models import StaffProfile
    from tests.audit.test_seals import sql
    from tests.factories import LAB_ADMIN, SIGNATORY

    admin = make_user("labadmin", LAB_ADMIN)
    site = User.objects.create_superuser("site", password="x" * 12)
    puppet = staff.account_create(username="puppet", roles=(SIGNATORY,), user=admin)
    grant = Authorisation.objects.get(user=puppet, work="sign")
    profile = StaffProfile.objects.get(user=puppet)
    assert grant.awaiting_confirmation and run_verify()[0] == 0
    sql("UPDATE auth_user SET is_superuser = %s WHERE id = %s", [True, admin.pk])
    sql("UPDATE calibration_staffprofile SET invited_by_id = NULL WHERE id = %s", [profile.pk])
    sql("UPDATE calibration_authorisation SET awaiting_confirmation = %s, confirmed_by_id = %s WHERE id = %s",
        [False, site.pk, grant.pk])
    status, out = run_verify()
    assert status == 1 and out.count("differs from its seal") == 3
    admin = User.objects.get(pk=admin.pk)
    admin.set_password("a-new-passphrase-2026")
    admin.save()
    staff.account_update(account=puppet, roles=(SIGNATORY,), active=True, user=site, title="Head of puppets")
    staff.authorisation_revoke(authorisation=grant, user=site, confirm_last=True)
    status, out = run_verify()
    assert status == 1 and "differs from its seal" not in out  # each row now agrees with its newest seal ...
    for label, pk, field in (("auth.user", admin.pk, "is_superuser"), ("calibration.staffprofile", profile.pk,
                                                                      "invited_by_id"),
                             ("calibration.authorisation", grant.pk, "awaiting_confirmation, confirmed_by_id")):
        assert f"{label} {pk}: its row differed from its seal" in out and f"in {field}" in out, (label, out)


def test_a_deleted_row_stays_found_when_a_new_row_takes_its_id(issued, people):
    """An outside tester's case: the newest history row deleted and its sequence set back; the next ordinary
    grant's history row took the id and its seal hid the deletion."""
    from django.db import connection

    from tests.audit.test_seals import sql
    from tests.factories import LAB_ADMIN

    admin = make_user("labadmin", LAB_ADMIN)
    newest = Authorisation.history.order_by("-history_id").first().history_id
    table = Authorisation.history.model._meta.db_table
    sql(f"DELETE FROM {table} WHERE history_id = %s", [newest])
    if connection.vendor == "sqlite":
        sql("UPDATE sqlite_sequence SET seq = %s WHERE name = %s", [newest - 1, table])
    else:
        sql(f"SELECT setval(pg_get_serial_sequence('{table}', 'history_id'), %s)", [newest - 1])
    assert run_verify()[0] == 1
    staff.authorisation_grant(account=people["tech"], work="review", valid_from=datetime.date.today(), user=admin)
    assert Authorisation.history.filter(history_id=newest).exists()  # the id was taken again
    status, out = run_verify()
    assert status == 1 and f"calibration.historicalauthorisation {newest}: its row differed" in out
    assert "a row of this id sealed before" in out
