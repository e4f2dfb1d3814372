"""What an outside tester found after the apps' split (issue #32): an invitation that cannot be mailed leaves
no account behind; the draft preview of a calibration whose figures cannot be computed says why (it was a 500);
a laboratory setting of a stated input that is not a number in its bounds stops the server with its name; a demo
load that stopped before its calibrator is said; the camera's and the comparator certificate's stated inputs
take the declared bounds."""

import math
import os
import subprocess
import sys

import pytest
from django.contrib.auth.models import User
from django.core.exceptions import ValidationError
from django.core.management import call_command
from django.core.management.base import CommandError
from django.urls import reverse

from accounts.roles import LAB_ADMIN
from audit.models import AuditEvent
from calibration.models import Camera
from equipment.models import EquipmentCertificate
from tests.factories import make_user
from tests.servers import ROOT


def test_an_invitation_that_cannot_be_mailed_leaves_no_account(client, settings, db):
    settings.EMAIL_BACKEND = "tests.mail.Unreachable"
    admin = make_user("labadmin", LAB_ADMIN)
    client.force_login(admin)
    events = AuditEvent.objects.count()
    response = client.post(reverse("calibration:staff"), {
        "username": "newperson", "email": "new@example.org", "first_name": "New", "last_name": "Person",
        "title": "", "roles": ["Reviewer"]})
    assert response.status_code == 503
    page = response.content.decode()
    assert "could not be mailed" in page and "nothing was saved" in page and "Connection refused" in page
    assert not User.objects.filter(username="newperson").exists()
    assert AuditEvent.objects.count() == events


def test_a_customer_invitation_that_cannot_be_mailed_leaves_no_account(client, settings, lab_setup, people):
    from calibration import services as lab
    from calibration.models import Customer

    settings.EMAIL_BACKEND = "tests.mail.Unreachable"
    customer = lab.record_create(model=Customer, fields={"name": "Aero Two"})
    client.force_login(make_user("admin2", LAB_ADMIN))
    response = client.post(reverse("reports:invite", args=[customer.pk]),
                           {"username": "ops9", "email": "ops9@example.org"})
    assert response.status_code == 503 and "could not be mailed" in response.content.decode()
    assert not User.objects.filter(username="ops9").exists()


def test_the_draft_preview_of_a_calibration_not_yet_certifiable_is_a_pdf_not_a_500(client, plate, seed_files,
                                                                                  people):
    from calibration import services as lab

    lab.rtables_upload(plate=plate, files=seed_files, user=people["tech"])
    lab.plate_create(calibration=plate.calibration, label="P3", orientation_deg=0.0)  # not reduced: no figures
    client.force_login(people["tech"])
    response = client.get(reverse("reports:preview", args=[plate.calibration_id]))
    assert response.status_code == 200 and response["Content-Type"] == "application/pdf"


@pytest.mark.parametrize(("value", "said"), [("nan", "must be a number from 1e-06 to 1"), ("5", "to 1 (mm)"),
                                             ("abc", "is not a number: 'abc'"), ("", "is not a number: ''")])
def test_a_laboratory_setting_out_of_its_bounds_stops_the_server_with_its_name(value, said):
    env = {**os.environ, "LAB_U_R_MM": value, "DJANGO_SETTINGS_MODULE": "config.settings.base"}
    done = subprocess.run([sys.executable, "-c", "import django; django.setup()"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode != 0
    assert "ImproperlyConfigured: LAB_U_R_MM" in done.stderr and said in done.stderr


def test_a_demo_load_stopped_before_its_calibrator_is_said(db):
    User.objects.create_superuser("site", password="x")  # the first thing the demo makes
    with pytest.raises(CommandError, match="loaded in part"):
        call_command("load_demo")


@pytest.mark.parametrize(("model", "field", "value"), [
    (Camera, "platen_flatness_mm", 5.0), (Camera, "platen_flatness_mm", math.nan),
    (EquipmentCertificate, "repeatability_mm", 5.0), (EquipmentCertificate, "scale_ppm", 1e6),
    (EquipmentCertificate, "flatness_mm", math.inf)])
def test_the_stated_inputs_of_a_camera_and_a_comparator_take_the_declared_bounds(model, field, value):
    with pytest.raises(ValidationError):
        model._meta.get_field(field).run_validators(value)
    model._meta.get_field(field).run_validators(0.001)
