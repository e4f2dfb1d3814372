"""What an issued certificate states cannot drift: snapshot, freeze, stated configuration (issue 12, 1-3)."""

import string

import pytest
from django.contrib.auth.models import User
from django.db import IntegrityError, transaction
from django.urls import reverse
from rest_framework.test import APIClient

from audit.models import AuditEvent
from calibration import services as lab
from calibration.models import Calibration, Camera, Customer, Plate
from reports import services
from reports.models import Certificate, CustomerMembership
from reports.reverify import reverify_certificate
from tests.factories import PASSWORD, make_user

# One issued certificate for the module: its tests try to change it inside their own savepoint; those that need
# a calibration in progress of their own are tests/reports/test_integrity_in_progress.py.
pytestmark = pytest.mark.usefixtures("certificate_world")


def camera_form(camera, **changes):
    fields = {"customer": camera.customer_id, "make": camera.make, "model": camera.model, "serial": camera.serial,
              "lens_make": camera.lens_make, "lens_model": camera.lens_model, "lens_serial": camera.lens_serial,
              "nominal_focal_length_mm": camera.nominal_focal_length_mm or "", "format": camera.format}
    return fields | changes


def test_an_issued_cameras_identity_cannot_change(client, issued, people):
    camera = issued.calibration.camera
    elsewhere = Customer.objects.create(name="Other Survey")
    client.force_login(people["tech"])
    for change in ({"serial": "FORGED-1"}, {"customer": elsewhere.pk}):
        response = client.post(reverse("calibration:camera-edit", args=[camera.pk]), camera_form(camera, **change))
        assert response.status_code == 400
        assert "has issued certificates, which state its identity" in response.content.decode()
    camera.refresh_from_db()
    assert camera.serial == "4711" and camera.customer.name == "Aero Survey"
    # what is not identity may change, and the change is an audit event with old and new values
    response = client.post(reverse("calibration:camera-edit", args=[camera.pk]),
                           camera_form(camera, format="230 x 230 mm"))
    assert response.status_code == 302
    event = AuditEvent.objects.filter(kind=AuditEvent.Kind.RECORD, object_id=str(camera.pk)).last()
    assert event.username == "tech" and event.data["changes"]["format"] == ["", "230 x 230 mm"]


def test_issued_certificates_read_their_snapshot_never_the_live_records(client, issued, people):
    """Even a change behind the application's back (the database itself) does not reach them."""
    first = issued.customer
    owner = make_user("owner", "Customer")
    CustomerMembership.objects.create(user=owner, customer=first)
    second = Customer.objects.create(name="Second Survey")
    intruder = make_user("intruder", "Customer")
    CustomerMembership.objects.create(user=intruder, customer=second)
    Camera.objects.filter(pk=issued.calibration.camera_id).update(serial="CHANGED", customer=second)

    page = client.get(reverse("reports:verify", args=[issued.number]) + f"?key={issued.verification_key}")
    assert "4711" in page.content.decode() and "CHANGED" not in page.content.decode()
    api = APIClient()
    api.force_authenticate(owner)
    listed = api.get(reverse("api-certificates")).json()["results"]
    assert [(c["number"], c["camera_serial"]) for c in listed] == [(issued.number, "4711")]
    api.force_authenticate(intruder)
    assert api.get(reverse("api-certificates")).json()["results"] == []
    assert api.get(reverse("api-certificate", args=[issued.number])).status_code == 404
    client.force_login(owner)
    portal = client.get(reverse("reports:portal")).content.decode()
    assert issued.number in portal and "s/n 4711" in portal
    assert client.get(reverse("reports:portal-pdf", args=[issued.number])).status_code == 200
    assert issued.snapshot["customer"]["name"] == "Aero Survey"


def test_the_admin_cannot_undo_the_freeze(client, issued):
    admin = User.objects.create_superuser("root", password=PASSWORD)
    client.force_login(admin)
    calibration = issued.calibration
    url = reverse("admin:calibration_calibration_change", args=[calibration.pk])
    response = client.post(url, {"camera": calibration.camera_id, "configuration": calibration.configuration_id,
                                 "status": "in_progress", "cfl_criterion": "balanced", "fit_min_deg": "20"})
    assert response.status_code == 403
    plate = calibration.plates.get()
    response = client.post(reverse("admin:calibration_plate_change", args=[plate.pk]),
                           {"calibration": calibration.pk, "label": "1A", "orientation_deg": "90"})
    assert response.status_code == 403
    calibration.refresh_from_db()
    assert calibration.status == Calibration.Status.ISSUED
    assert Plate.objects.get(pk=plate.pk).orientation_deg == 0.0


def test_a_calibration_is_issued_once_whatever_its_status_says(issued, people):
    calibration = issued.calibration
    Calibration.objects.filter(pk=calibration.pk).update(status=Calibration.Status.ACCEPTED)  # by hand
    calibration.refresh_from_db()
    with pytest.raises(services.WorkflowError, match=f"already has certificate {issued.number}"):
        services.certificate_issue(calibration=calibration, user=people["signatory"], password=PASSWORD)
    # and the database itself refuses a second current certificate of one calibration
    with pytest.raises(IntegrityError), transaction.atomic():
        Certificate.objects.create(number="CAL-2026-9999", calibration=calibration, customer=issued.customer,
                                   stored_as="x", sha256="0" * 64, issued_at=issued.issued_at,
                                   signatory=people["signatory"], signatory_role="Signatory")


def test_an_amendment_stays_with_the_customer_it_was_issued_to(issued, people):
    amendment = services.certificate_amend(certificate=issued, user=people["signatory"], password=PASSWORD,
                                           reason="Address corrected")
    assert amendment.customer == issued.customer and amendment.snapshot["camera"]["serial"] == "4711"


def test_reverify_checks_the_stated_configuration(issued, seed_dir):
    assert reverify_certificate(issued) == []
    other = lab.calibrator_configuration_create(
        calibrator=issued.calibration.configuration.calibrator,
        file=lab.UploadedFile("calibrator.csv", (seed_dir / "calibrator.csv").read_bytes()))
    snapshot = issued.snapshot | {"configuration": issued.snapshot["configuration"] | {"id": other.pk}}
    Certificate.objects.filter(pk=issued.pk).update(snapshot=snapshot)
    issued.refresh_from_db()
    assert [d.path for d in reverify_certificate(issued)] == ["stated calibrator configuration"]


@pytest.mark.parametrize(("typed", "message"), [
    ("tech\u200b", "invisible or control characters"),
    ("ｔｅｃｈ", "The username &#x27;tech&#x27; is taken."),  # NFKC: the same name as the technician's
    ("new client", "Enter a valid username"),
    ("r\u0435viewer", "may not mix scripts (cyrillic, latin)"),  # a Cyrillic е: a look-alike of 'reviewer'
])
def test_invited_usernames_follow_djangos_rules_after_normalisation(client, issued, people, typed, message):
    from tests.factories import grant

    client.force_login(grant(people["tech"], "Lab administrator"))
    before = User.objects.count()
    response = client.post(reverse("reports:invite", args=[issued.customer.pk]),
                           {"username": typed, "email": "x@example.org"})
    assert response.status_code == 400 and message in response.content.decode()
    assert User.objects.count() == before


def test_one_rule_for_a_calibration_through_page_api_and_admin(client, calibration, people):
    """500 degrees C and a calibration before the camera arrived: refused alike everywhere."""
    from tests.factories import grant

    fields = {"camera": calibration.camera_id, "configuration": calibration.configuration_id,
              "received_on": "2026-12-05", "cfl_criterion": "balanced", "fit_min_deg": "20"}
    bad = [({"temperature_c": "500"}, "temperature_c", "less than or equal to 60"),
           ({"calibrated_on": "2026-12-01"}, "calibrated_on", "before the date the camera was received")]
    before = Calibration.objects.count()
    client.force_login(people["tech"])
    api = APIClient()
    api.force_authenticate(people["tech"])
    admin = User.objects.create_superuser("root", password=PASSWORD)
    for change, field, message in bad:
        page = client.post(reverse("calibration:calibration-new"), fields | change)
        assert page.status_code == 400 and message in str(page.context["form"].errors[field])
        response = api.post(reverse("api-calibrations"), {
            "camera": calibration.camera_id, "calibrator": calibration.configuration.calibrator_id,
            "received_on": "2026-12-05", **change}, format="json")
        assert response.status_code == 400 and message in str(response.json()[field])
    client.force_login(grant(admin))
    for change, field, message in bad:
        response = client.post(reverse("admin:calibration_calibration_add"), fields | change)
        assert response.status_code == 200 and message in str(response.context["adminform"].form.errors[field])
    assert Calibration.objects.count() == before


def test_verification_shows_details_only_with_the_printed_key(client, issued, tmp_path):
    import subprocess

    url = reverse("reports:verify", args=[issued.number])
    assert len(issued.verification_key) >= 16
    plain = client.get(url).content.decode()
    assert '<td class="verdict" data-label="Status">valid</td>' in plain  # the cell itself, not "invalid"
    assert "4711" not in plain and issued.sha256 not in plain
    assert "4711" not in client.get(url + "?key=guess").content.decode()
    keyed = client.get(url + f"?key={issued.verification_key}").content.decode()
    assert "4711" in keyed and issued.sha256 in keyed
    path = tmp_path / "c.pdf"
    path.write_bytes(bytes(issued.pdf))
    text = subprocess.run(["pdftotext", str(path), "-"], capture_output=True, text=True, check=True).stdout
    assert f"?key={issued.verification_key}" in "".join(text.split())  # the printed link carries it


def test_a_verification_key_survives_being_printed_at_the_end_of_a_line():
    """A key ending in "-" printed at a line's end read back without it (pdftotext takes it for a hyphenation,
    as a reader may): keys are letters and digits only, none a reader can take for another."""
    from reports.services import verification_key

    keys = {verification_key() for _ in range(2000)}
    assert len(keys) == 2000 and {len(k) for k in keys} == {20}
    characters = set("".join(keys))
    assert characters <= set(string.ascii_letters + string.digits) - set("0O1lI")
    assert len(characters) == 57  # all of the alphabet is used: 20 characters of 57 are 116 bits


def test_no_event_for_a_number_that_does_not_exist_and_a_rate_limit(client, issued, settings):
    from django.core.cache import cache
    from django.core.files.uploadedfile import SimpleUploadedFile

    cache.clear()
    events = AuditEvent.objects.count()
    response = client.post(reverse("reports:verify", args=["CAL-2026-0999"]),
                           {"pdf": SimpleUploadedFile("x.pdf", b"%PDF-1.7")})
    assert response.status_code == 404 and AuditEvent.objects.count() == events
    settings.VERIFY_RATE_PER_MINUTE = 3
    statuses = [client.get(reverse("reports:verify", args=[issued.number])).status_code for _ in range(4)]
    assert statuses[-1] == 429 and 429 not in statuses[:2]


def test_an_anonymous_request_body_is_capped(client, settings):
    settings.MAX_ANONYMOUS_REQUEST_BYTES = 1000
    response = client.generic("POST", reverse("reports:verify", args=["CAL-2026-0001"]), b"x" * 5000,
                              content_type="application/octet-stream")
    assert response.status_code == 413 and "larger than" in response.content.decode()
    api = client.generic("POST", reverse("api-token"), b"x" * 5000, content_type="application/json")
    assert api.status_code == 413 and "larger than" in api.json()["detail"]
