"""An insider with SQL but no key (issue #29, 6): what the workflow and the certificate rest on is sealed,
every field of it, and ``verify_audit`` names a record changed, or deleted, outside the application."""

import pytest
from django.apps import apps

from audit import seals
from calibration.models import Authorisation, Calibration, ModelCheckDecision
from reports.models import CustomerMembership, WorkflowEvent
from tests.audit.test_insider import run_verify
from tests.factories import CUSTOMER, make_user


def test_a_seal_holds_every_field_but_those_it_says_it_leaves_out():
    """Derived from the model: a field left out of a seal must be named here, with its reason in SEALED."""
    assert {label: left_out for label, left_out in seals.SEALED.items() if left_out} == {
        "auth.user": ("password", "last_login"),  # the hash sealed as its HMAC; the time of each login
        "calibration.reduction": ("result",), "calibration.certifiedevaluation": ("inputs", "result")}  # digests
    for label in seals.SEALED:
        model = apps.get_model(*label.split("."))
        fields = {f.attname for f in model._meta.concrete_fields if not f.primary_key} - set(seals.SEALED[label])
        assert fields <= set(seals.sealed_fields(model)), label
    for required in ("calibration.calibration", "reports.workflowevent", "calibration.modelcheckdecision",
                     "reports.customermembership", "calibration.specification", "calibration.equipment",
                     "calibration.camera", "calibration.customer", "calibration.plate", "calibration.reduction",
                     "calibration.certifiedevaluation"):
        assert required in seals.SEALED, required


def test_the_honest_lab_verifies(issued):
    status, out = run_verify()
    assert status == 0, out


@pytest.mark.parametrize("insider", [
    "calibration set to accepted", "decision's cause edited", "workflow comment edited", "authorisation deleted",
    "customer user moved", "signatory changed", "evaluation forged", "reduction's orientation flipped",
    "collimator angle edited", "camera serial edited"])
def test_what_an_insider_changes_with_sql_alone_is_named(issued, people, insider):
    calibration = issued.calibration
    if insider == "calibration set to accepted":
        draft = Calibration.objects.exclude(pk=calibration.pk).first() or calibration
        Calibration.objects.filter(pk=draft.pk).update(status="accepted")
        expected = f"calibration {draft.pk}: differs from its seal"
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
        from calibration.models import Collimator

        collimator = Collimator.objects.filter(configuration=calibration.configuration).first()
        Collimator.objects.filter(pk=collimator.pk).update(beta_deg=collimator.beta_deg + 0.001)
        expected = "in collimators_sha256"
    else:
        from calibration.models import Camera

        Camera.objects.filter(pk=calibration.camera_id).update(serial="OTHER-9")
        expected = "in serial"
    status, out = run_verify()
    assert status != 0 and expected in out, out
