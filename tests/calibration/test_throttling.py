"""Login throttling: after repeated failures the username is locked from that address,
even for the right password, on every login path; the lock is an audit event."""

from django.urls import reverse
from rest_framework.test import APIClient

from calibration.models import AuditEvent

LIMIT = 5


def test_the_login_page_locks_after_repeated_failures(client, technician):
    for _ in range(LIMIT):
        client.post(reverse("login"), {"username": "tech", "password": "wrong"})
    response = client.post(reverse("login"), {"username": "tech", "password": "calibrate-test-pw"})
    assert response.status_code == 429
    assert "Too many failed logins" in response.content.decode()
    assert "_auth_user_id" not in client.session
    assert AuditEvent.objects.filter(kind="lockout", username="tech").exists()
    assert AuditEvent.objects.filter(kind="login_failed").count() >= LIMIT


def test_the_api_token_endpoint_locks_too(technician):
    api = APIClient()
    for _ in range(LIMIT):
        api.post(reverse("api-token"), {"username": "tech", "password": "wrong"}, format="json")
    response = api.post(reverse("api-token"), {"username": "tech", "password": "calibrate-test-pw"}, format="json")
    assert response.status_code == 429
    assert "token" not in response.content.decode()


def test_the_signing_password_locks_too(client, db, seed_dir):
    from calibration import services as lab
    from calibration.models import Calibrator
    from tests.reports.conftest import PASSWORD, accepted, make_user, new_calibration

    people = {"tech": make_user("tech", "Technician"), "reviewer": make_user("reviewer", "Reviewer"),
              "signatory": make_user("signatory", "Signatory")}
    configuration = lab.calibrator_configuration_create(
        calibrator=Calibrator.objects.create(name="C", serial="C-1"),
        file=lab.UploadedFile("calibrator.csv", (seed_dir / "calibrator.csv").read_bytes()))
    calibration = accepted(new_calibration(configuration, seed_dir, people["tech"]), people)
    client.force_login(people["signatory"])
    url = reverse("reports:issue", args=[calibration.pk])
    for _ in range(LIMIT):
        client.post(url, {"password": "wrong"})
    response = client.post(url, {"password": PASSWORD}, follow=True)
    assert "signing is locked for a while" in response.content.decode()
    calibration.refresh_from_db()
    assert calibration.status == "accepted" and not calibration.certificates.exists()
