"""One submission per form (common/once.py): a second post of the same form acts not at all, and a
refused one may be sent again (issue #23: the upload's double post had no test; a failed signature burned
its token)."""

from django.core.files.uploadedfile import SimpleUploadedFile
from django.urls import reverse

from calibration.models import Reduction, RTable
from common import once
from reports.models import Certificate
from tests.factories import PASSWORD, SEED, accepted


def files(first=None):
    return [SimpleUploadedFile("I-II.csv", first or (SEED / "I-II.csv").read_bytes(), "text/csv"),
            SimpleUploadedFile("III-IV.csv", (SEED / "III-IV.csv").read_bytes(), "text/csv")]


def test_the_same_upload_posted_twice_stores_two_rtables_and_one_reduction(client, plate, technician):
    client.force_login(technician)
    token = once.new_token()
    url = reverse("calibration:plate-upload", args=[plate.pk])
    form = {"fit_min_deg": "20", "cfl_criterion": "balanced", once.FIELD: token}
    first = client.post(url, {**form, "files": files()}, follow=True)
    second = client.post(url, {**form, "files": files()}, follow=True)
    assert "Stored 2 r-tables and reduced the plate." in first.content.decode()
    assert "That request was already received" in second.content.decode()
    assert RTable.objects.filter(plate=plate).count() == 2
    assert Reduction.objects.filter(plate=plate).count() == 1


def test_a_form_without_its_token_does_nothing(client, plate, calibration, technician, people):
    """A stripped token field would let a double post through: the pages' forms must carry one (issue #23)."""
    client.force_login(technician)
    form = {"fit_min_deg": "20", "cfl_criterion": "balanced", "files": files()}
    for token in ({}, {once.FIELD: ""}):
        response = client.post(reverse("calibration:plate-upload", args=[plate.pk]), {**form, **token}, follow=True)
        assert once.NO_TOKEN in response.content.decode().replace("&#x27;", "'")
    assert not RTable.objects.filter(plate=plate).exists()
    accepted(calibration, people)
    client.force_login(people["signatory"])
    response = client.post(reverse("reports:issue", args=[calibration.pk]), {"password": PASSWORD}, follow=True)
    assert once.NO_TOKEN in response.content.decode().replace("&#x27;", "'")
    assert not Certificate.objects.exists()


def test_a_refused_upload_may_be_sent_again_with_the_same_form(client, plate, technician):
    client.force_login(technician)
    token = once.new_token()
    url = reverse("calibration:plate-upload", args=[plate.pk])
    form = {"fit_min_deg": "20", "cfl_criterion": "balanced", once.FIELD: token}
    refused = client.post(url, {**form, "files": files(b"bank,beta_nominal_deg,r_mm\nI,7.5,x\n")})
    assert refused.status_code == 400 and not RTable.objects.filter(plate=plate).exists()
    again = client.post(url, {**form, "files": files()}, follow=True)
    assert "Stored 2 r-tables and reduced the plate." in again.content.decode()


def test_a_wrong_password_does_not_burn_the_signing_form(client, calibration, people):
    accepted(calibration, people)
    client.force_login(people["signatory"])
    token = once.new_token()
    url = reverse("reports:issue", args=[calibration.pk])
    wrong = client.post(url, {"password": "not it", once.FIELD: token}, follow=True)
    assert "The password is not right" in wrong.content.decode() and not Certificate.objects.exists()
    right = client.post(url, {"password": PASSWORD, once.FIELD: token}, follow=True)
    assert "Issued certificate CAL-" in right.content.decode()
    twice = client.post(url, {"password": PASSWORD, once.FIELD: token}, follow=True)
    assert "already received" in twice.content.decode() and Certificate.objects.count() == 1


def test_an_identical_file_uploaded_again_changes_nothing(client, plate, technician):
    """Issue #22, 7: re-uploading the same file made a superseded twin and a new reduction."""
    from rest_framework.test import APIClient

    client.force_login(technician)
    url = reverse("calibration:plate-upload", args=[plate.pk])
    form = {"fit_min_deg": "20", "cfl_criterion": "balanced"}
    client.post(url, {**form, "files": files(), once.FIELD: once.new_token()})
    again = client.post(url, {**form, "files": files(), once.FIELD: once.new_token()}, follow=True)
    assert "I-II.csv, III-IV.csv: already uploaded, nothing changed." in again.content.decode()
    api = APIClient()
    api.force_authenticate(technician)
    response = api.post(reverse("api-plate-rtables", args=[plate.pk]), {"files": files()[:1]}, format="multipart")
    assert response.status_code == 200 and response.json()["unchanged"] == ["I-II.csv"]
    assert RTable.objects.filter(plate=plate).count() == 2 and Reduction.objects.filter(plate=plate).count() == 1
    # one identical and one new: only the new one is stored, and the plate reduced again
    changed = files((SEED / "I-II.csv").read_bytes() + b"\n")
    client.post(url, {**form, "files": changed, once.FIELD: once.new_token()})
    assert RTable.objects.filter(plate=plate).count() == 3 and Reduction.objects.filter(plate=plate).count() == 2


def test_the_token_alone_stops_a_second_amendment(client, issued, people):
    """The workflow's state would not stop this one (an administrative amendment may follow another), so the
    one-time token is what keeps a double post to one amendment (issue #23)."""
    client.force_login(people["signatory"])
    token = once.new_token()
    url = reverse("reports:amend", args=[issued.number])
    form = {"password": PASSWORD, "reason": "The customer's address was misspelt.", once.FIELD: token}
    assert "Issued amendment 1" in client.post(url, form, follow=True).content.decode()
    second = client.post(url, form, follow=True)
    assert "already received" in second.content.decode()
    assert Certificate.objects.filter(number=issued.number).count() == 2
    # with a fresh token (a second, deliberate amendment) the workflow allows it: the token made the difference
    assert "Issued amendment 2" in client.post(url, {**form, once.FIELD: once.new_token()},
                                               follow=True).content.decode()
