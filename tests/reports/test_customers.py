"""A customer reaches their own cameras and issued certificates, and nothing else."""

import pytest
from django.contrib.auth.models import User
from django.urls import reverse
from rest_framework.test import APIClient

from reports import services
from reports.models import CustomerMembership
from tests.factories import PASSWORD, accept_invitation, accepted, invitation_link, make_user, new_calibration

# One issued certificate for the module, of the customer whose portal the tests open; other calibrations are
# made inside each test's own savepoint.
pytestmark = pytest.mark.usefixtures("certificate_world")


def other_customers_certificate(lab_setup, seed_dir, people):
    calibration = new_calibration(lab_setup, seed_dir, people["tech"], customer_name="Rival Mapping", serial="999")
    return services.certificate_issue(calibration=accepted(calibration, people), user=people["signatory"],
                                      password=PASSWORD)


def test_the_portal_shows_own_cameras_and_issued_certificates(client, issued, customer_user, lab_setup, seed_dir,
                                                             people):
    draft = new_calibration(lab_setup, seed_dir, people["tech"])  # same camera, not issued
    client.force_login(customer_user)
    response = client.get("/", follow=True)
    assert response.redirect_chain[-1][0] == reverse("reports:portal")
    assert "Wild RC8 s/n 4711" in response.content.decode()
    response = client.get(reverse("reports:portal-camera", args=[issued.calibration.camera_id]))
    html = response.content.decode()
    assert issued.number in html and html.count("Download PDF") == 1
    assert draft.certificates.count() == 0
    response = client.get(reverse("reports:portal-pdf", args=[issued.number]))
    assert response.status_code == 200 and response.content == bytes(issued.pdf)


def test_another_customers_camera_certificate_and_pdf_are_404(client, issued, customer_user, lab_setup, seed_dir,
                                                             people):
    theirs = other_customers_certificate(lab_setup, seed_dir, people)
    client.force_login(customer_user)
    assert client.get(reverse("reports:portal-camera", args=[theirs.calibration.camera_id])).status_code == 404
    assert client.get(reverse("reports:portal-pdf", args=[theirs.number])).status_code == 404
    assert client.get(reverse("reports:portal-pdf", args=[theirs.number]) + "?revision=0").status_code == 404
    assert client.get(reverse("reports:portal-pdf", args=[issued.number]) + "?revision=x").status_code == 404
    # and no staff page or staff download
    for url in (reverse("reports:pdf", args=[theirs.number]), reverse("calibration:cameras"),
                reverse("calibration:camera", args=[theirs.calibration.camera_id]),
                reverse("reports:preview", args=[theirs.calibration_id])):
        assert client.get(url).status_code in (403, 404), url

    api = APIClient()
    api.force_authenticate(customer_user)
    listed = api.get(reverse("api-certificates")).json()["results"]
    assert [c["number"] for c in listed] == [issued.number]
    assert api.get(reverse("api-certificate", args=[theirs.number])).status_code == 404
    assert api.get(reverse("api-certificate-pdf", args=[theirs.number])).status_code == 404
    assert api.get(reverse("api-certificate-pdf", args=[issued.number])).content == bytes(issued.pdf)
    assert api.get(reverse("api-cameras")).status_code == 403
    assert api.get(reverse("api-plate-reduction", args=[theirs.calibration.plates.get().pk])).status_code == 403


def test_staff_invite_a_customer_user(client, issued, people):
    from tests.factories import grant

    client.force_login(people["tech"])
    assert client.get(reverse("reports:invite", args=[issued.calibration.camera.customer_id])).status_code == 403
    client.force_login(grant(people["tech"], "Lab administrator"))
    customer = issued.calibration.camera.customer
    response = client.post(reverse("reports:invite", args=[customer.pk]),
                           {"username": "newclient", "email": "new@example.org"}, follow=True)
    assert response.status_code == 200
    membership = CustomerMembership.objects.get(user__username="newclient")
    assert membership.customer == customer and not membership.user.has_usable_password()
    link = invitation_link("new@example.org")  # mailed to the invitee; the inviter's page never shows it
    assert "/accounts/invitation/" in link and link not in response.content.decode()
    # the new user chooses a password on the lab's own page, then is told to log in
    client.logout()
    form_url = accept_invitation(client, link)  # the page posts the link's fragment: a session token
    html = client.get(form_url).content.decode()
    assert "Choose your password" in html and "Django administration" not in html and "newclient" in html
    done = client.post(form_url, {"new_password1": "a-long-passphrase-2026",
                                  "new_password2": "a-long-passphrase-2026"}, follow=True)
    assert "Your password is set. Log in with it." in done.content.decode()
    assert done.redirect_chain[-1][0] == reverse("login")
    client.force_login(people["tech"])
    response = client.post(reverse("reports:invite", args=[customer.pk]),
                           {"username": "NewClient", "email": "x@example.org"})
    assert response.status_code == 400 and "taken" in response.content.decode()


def test_the_api_workflow_and_certificate_revisions(lab_setup, seed_dir, people):
    calibration = new_calibration(lab_setup, seed_dir, people["tech"])
    api = APIClient()
    api.force_authenticate(people["tech"])
    refused = api.post(reverse("api-submit", args=[calibration.pk]))
    assert refused.status_code == 409 and [item["key"] for item in refused.json()["blocking"]] == ["model_check_failed"]
    api.force_authenticate(people["reviewer"])
    decision = api.post(reverse("api-model-check-decision", args=[calibration.pk]),
                        {"cause": "the diameters differ beyond the model", "decision": "issue_scaled"}, format="json")
    assert decision.status_code == 201
    api.force_authenticate(people["tech"])
    assert api.post(reverse("api-submit", args=[calibration.pk])).json()["status"] == "submitted"
    api.force_authenticate(people["reviewer"])
    response = api.post(reverse("api-review", args=[calibration.pk]), {"accept": True, "comment": "fine"},
                        format="json")
    assert response.json()["status"] == "accepted"
    api.force_authenticate(people["signatory"])
    assert api.post(reverse("api-issue", args=[calibration.pk]), {"password": "nope"}).status_code == 409
    response = api.post(reverse("api-issue", args=[calibration.pk]), {"password": PASSWORD})
    assert response.status_code == 201
    number = response.json()["certificate"]
    assert response.json()["status"] == "issued" and number.startswith("CAL-")
    first = calibration.certificates.get()
    services.certificate_amend(certificate=first, user=people["signatory"], password=PASSWORD, reason="fix")
    detail = api.get(reverse("api-certificate", args=[number])).json()
    assert [(r["revision"], r["status"]) for r in detail["revisions"]] == [(0, "superseded"), (1, "valid")]
    assert api.get(reverse("api-certificate-pdf", args=[number]) + "?revision=0").content == bytes(first.pdf)
    latest = api.get(reverse("api-certificate-pdf", args=[number])).content
    assert latest == bytes(calibration.certificates.get(revision=1).pdf)
    # a frozen calibration refuses uploads through the API too, even from its technician
    api.force_authenticate(people["tech"])
    plate = calibration.plates.get()
    response = api.post(reverse("api-plate-rtables", args=[plate.pk]), {"files": [
        __import__("django.core.files.uploadedfile", fromlist=["x"]).SimpleUploadedFile(
            "I-II.csv", (seed_dir / "I-II.csv").read_bytes())]}, format="multipart")
    assert response.status_code == 409


def test_a_customer_account_without_membership_sees_no_portal(client, db):
    user = make_user("loner", "Customer")
    client.force_login(user)
    assert client.get(reverse("reports:portal")).status_code == 404


def test_an_invited_user_chooses_a_password_that_the_validators_accept(client, issued, people):
    from tests.factories import grant

    client.force_login(grant(people["tech"], "Lab administrator"))
    client.post(reverse("reports:invite", args=[issued.calibration.camera.customer_id]),
                {"username": "fresh", "email": "fresh@example.org"})
    link = invitation_link("fresh@example.org")
    client.logout()
    form_url = accept_invitation(client, link)
    response = client.post(form_url, {"new_password1": "123", "new_password2": "123"})
    assert response.status_code == 200
    errors = " ".join(response.context["form"].errors["new_password2"])
    assert "too short" in errors and "entirely numeric" in errors
    response = client.post(form_url, {"new_password1": "plates-and-collimators-42",
                                      "new_password2": "plates-and-collimators-42"})
    assert response.status_code == 302
    assert User.objects.get(username="fresh").check_password("plates-and-collimators-42")


def test_an_invitation_is_used_by_post_and_its_token_never_rides_in_an_address(client, issued, people):
    """Issue #23: the token sat in the access log (a GET path) for days. It rides in the link's fragment,
    which browsers do not send, and is posted; a token in the path is not read; a wrong one is refused."""
    from urllib.parse import urlsplit

    from tests.factories import grant

    client.force_login(grant(people["tech"], "Lab administrator"))
    client.post(reverse("reports:invite", args=[issued.calibration.camera.customer_id]),
                {"username": "fresh", "email": "fresh@example.org"})
    link = urlsplit(invitation_link("fresh@example.org"))
    client.logout()
    assert link.fragment and link.fragment not in link.path + link.query
    page = client.get(link.path)
    assert page.status_code == 200 and 'name="token"' in page.content.decode()
    uid = link.path.rstrip("/").rsplit("/", 1)[1]
    old_style = client.get(f"/accounts/reset/{uid}/{link.fragment}/")  # the token in the request line
    assert old_style.status_code == 302 and old_style["Location"] == link.path
    assert "_password_reset_token" not in client.session
    wrong = client.post(link.path, {"token": link.fragment[:-1] + ("x" if link.fragment[-1] != "x" else "y")})
    assert wrong.status_code == 400 and "This link no longer works" in wrong.content.decode()
    assert "Choose your password" in client.get(accept_invitation(client, link.geturl())).content.decode()


def test_a_user_changes_their_password_in_the_labs_page_and_other_sessions_end(client, issued):
    from django.test import Client

    user = services.customer_invite(customer=issued.calibration.camera.customer, username="ops",
                                    password="first-password-of-ops")
    elsewhere = Client()
    elsewhere.force_login(user)
    client.force_login(user)
    page = client.get(reverse("password_change")).content.decode()
    assert "Change your password" in page and "Django administration" not in page
    assert 'href="/accounts/password/"' in page  # in the navigation
    refused = client.post(reverse("password_change"), {"old_password": "wrong", "new_password1": "x",
                                                       "new_password2": "x"})
    assert refused.status_code == 200 and 'role="alert"' in refused.content.decode()
    assert User.objects.get(pk=user.pk).check_password("first-password-of-ops")
    response = client.post(reverse("password_change"), {
        "old_password": "first-password-of-ops", "new_password1": "plates-and-collimators-42",
        "new_password2": "plates-and-collimators-42"}, follow=True)
    assert "Your password is changed." in response.content.decode()
    assert response.redirect_chain[-1][0] == reverse("reports:portal")  # where a customer starts
    assert User.objects.get(pk=user.pk).check_password("plates-and-collimators-42")
    assert elsewhere.get(reverse("reports:portal")).status_code == 302  # the other session is logged out
