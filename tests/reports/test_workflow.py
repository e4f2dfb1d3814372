"""Separation of duties, freezing on issue, amendments and the verification page."""

import hashlib
from unittest import mock

import pytest
from django.core.files.uploadedfile import SimpleUploadedFile
from django.urls import reverse

from calibration import services as lab
from calibration.models import Calibration, Plate, Reduction
from reports import services
from reports.models import Certificate, WorkflowEvent
from tests.factories import PASSWORD, accepted, decided, new_calibration, once


def test_submit_needs_a_technician_and_reduced_plates(calibration, people, lab_setup, seed_dir):
    with pytest.raises(services.WorkflowError, match="Only a technician"):
        services.calibration_submit(calibration=calibration, user=people["reviewer"])
    Plate.objects.create(calibration=calibration, label="2B", orientation_deg=180)
    with pytest.raises(services.WorkflowError, match="Every plate needs a reduction"):
        services.calibration_submit(calibration=calibration, user=people["tech"])


def test_a_reviewer_never_reviews_what_they_uploaded_or_reduced(lab_setup, seed_dir, people):
    calibration = new_calibration(lab_setup, seed_dir, people["both"])  # uploaded by a technician-reviewer
    decided(calibration, people)
    services.calibration_submit(calibration=calibration, user=people["both"])
    with pytest.raises(services.WorkflowError, match="another reviewer must review it"):
        services.calibration_review(calibration=calibration, user=people["both"], accept=True)
    with pytest.raises(services.WorkflowError, match="Only a reviewer"):
        services.calibration_review(calibration=calibration, user=people["tech"], accept=True)
    services.calibration_review(calibration=calibration, user=people["reviewer"], accept=True)
    assert Calibration.objects.get(pk=calibration.pk).status == "accepted"


def test_a_reduction_by_another_person_also_bars_them_from_review(calibration, people):
    lab.plate_reduce(plate=calibration.plates.get(), user=people["both"], fit_min_deg=20.0)
    decided(calibration, people)
    services.calibration_submit(calibration=calibration, user=people["tech"])
    with pytest.raises(services.WorkflowError, match="another reviewer"):
        services.calibration_review(calibration=calibration, user=people["both"], accept=True)


def test_acceptance_prepares_the_certificate_so_that_issuing_only_lays_it_out(calibration, people):
    from django.core.cache import caches

    from calibration import plots
    from calibration.models import CertifiedEvaluation

    caches["figures"].clear()
    reduction = calibration.plates.get().reductions.get()
    assert not CertifiedEvaluation.objects.filter(calibration=calibration).exists()
    accepted(calibration, people)
    evaluation = CertifiedEvaluation.objects.get(calibration=calibration)
    drawn = []
    with mock.patch.object(plots, "figure3_svg", side_effect=lambda *a, **k: drawn.append(a)):
        plots.plate_figures(reduction.result, print_=True)  # from the cache: nothing drawn again
        certificate = services.certificate_issue(calibration=calibration, user=people["signatory"],
                                                 password=PASSWORD)
    assert drawn == []
    assert CertifiedEvaluation.objects.filter(calibration=calibration).count() == 1
    assert certificate.certified == evaluation


def test_sending_back_needs_a_comment_and_reopens_the_calibration(calibration, people):
    decided(calibration, people)
    services.calibration_submit(calibration=calibration, user=people["tech"])
    with pytest.raises(services.WorkflowError, match="Say why"):
        services.calibration_review(calibration=calibration, user=people["reviewer"], accept=False)
    services.calibration_review(calibration=calibration, user=people["reviewer"], accept=False,
                                comment="Plate 1A r at 7.5 looks off; remeasure.")
    calibration.refresh_from_db()
    assert calibration.status == "in_progress"
    assert [e.kind for e in WorkflowEvent.objects.filter(calibration=calibration)] == ["decided", "submitted",
                                                                                       "returned"]


def test_issue_needs_a_signatory_with_the_right_password(calibration, people):
    accepted(calibration, people)
    with pytest.raises(services.WorkflowError, match="Only a signatory"):
        services.certificate_issue(calibration=calibration, user=people["reviewer"], password=PASSWORD)
    with pytest.raises(services.WorkflowError, match="password is not right"):
        services.certificate_issue(calibration=calibration, user=people["signatory"], password="wrong")
    assert Certificate.objects.count() == 0
    certificate = services.certificate_issue(calibration=calibration, user=people["signatory"], password=PASSWORD)
    assert certificate.sha256 == hashlib.sha256(bytes(certificate.pdf)).hexdigest()
    with pytest.raises(services.WorkflowError, match="accepted in review"):
        services.certificate_issue(calibration=calibration, user=people["signatory"], password=PASSWORD)


def test_an_issued_calibration_is_frozen_and_its_pdf_never_changes(issued, people, seed_dir, client):
    calibration, original = issued.calibration, bytes(issued.pdf)
    plate = calibration.plates.get()
    files = [lab.UploadedFile("I-II.csv", (seed_dir / "I-II.csv").read_bytes())]
    with pytest.raises(lab.CalibrationFrozen):
        lab.rtables_upload(plate=plate, files=files, user=people["tech"])
    with pytest.raises(lab.CalibrationFrozen):
        lab.plate_reduce(plate=plate, user=people["tech"], cfl_criterion="least-squares")
    with pytest.raises(lab.CalibrationFrozen):
        lab.plate_create(calibration=calibration, label="3C")
    client.force_login(people["tech"])
    response = client.post(reverse("calibration:calibration-edit", args=[calibration.pk]),
                           {"camera": calibration.camera_id, "configuration": calibration.configuration_id,
                            "temperature_c": "30"})
    assert response.status_code == 302
    calibration.refresh_from_db()
    assert calibration.temperature_c == 20.5
    assert Reduction.objects.filter(plate=plate).count() == 1

    amendment = services.certificate_amend(certificate=issued, user=people["signatory"], password=PASSWORD,
                                           reason="Customer address corrected.")
    issued.refresh_from_db()
    assert bytes(issued.pdf) == original
    assert issued.sha256 == hashlib.sha256(original).hexdigest()
    assert issued.superseded_at is not None and amendment.superseded_at is None
    assert (amendment.number, amendment.revision, amendment.amends) == (issued.number, 1, issued)


def test_the_amendment_pdf_says_what_it_amends_and_why(issued, people, tmp_path):
    from .test_certificate_pdf import pdf_pages_text

    amendment = services.certificate_amend(certificate=issued, user=people["signatory"], password=PASSWORD,
                                           reason="Temperature was 20.5 °C, not 25 °C.")
    text = " ".join("\n".join(pdf_pages_text(bytes(amendment.pdf), tmp_path)).split())
    assert f"Amendment 1 to certificate {issued.number}" in text
    assert "Temperature was 20.5 °C, not 25 °C." in text
    with pytest.raises(services.WorkflowError, match="already superseded"):
        services.certificate_amend(certificate=issued, user=people["signatory"], password=PASSWORD, reason="again")
    with pytest.raises(services.WorkflowError, match="needs its reason"):
        services.certificate_amend(certificate=amendment, user=people["signatory"], password=PASSWORD, reason=" ")


def test_verification_page_for_valid_superseded_unknown_and_tampered(client, issued, people):
    url = reverse("reports:verify", args=[issued.number]) + f"?key={issued.verification_key}"  # as printed
    response = client.get(url)
    assert response.status_code == 200
    html = response.content.decode()
    assert issued.sha256 in html and "4711" in html and ">valid<" in html
    # the verdict first (the QR code's link carries the key): green, genuine and current
    assert html.index('id="verdict"') < html.index("<h2>Check a file</h2>") < html.index("<h2>Revisions</h2>")
    assert 'class="verdict-box good" id="verdict"' in html and "Genuine and current." in html

    pdf = bytes(issued.pdf)
    response = client.post(url, {"pdf": SimpleUploadedFile("c.pdf", pdf, "application/pdf")})
    html = response.content.decode()
    assert 'class="verdict-box good" id="verdict"' in html
    assert "<strong>Genuine.</strong> The file is byte-identical to revision 0" in html
    tampered = pdf.replace(b"153.292", b"153.293") if b"153.292" in pdf else pdf[:-10] + b"0000000000"
    response = client.post(url, {"pdf": SimpleUploadedFile("c.pdf", tampered, "application/pdf")})
    assert 'class="verdict-box bad"' in response.content.decode()
    assert "<strong>Not genuine.</strong>" in response.content.decode()
    assert "Issued: not a revision this laboratory issued" in response.content.decode()

    amendment = services.certificate_amend(certificate=issued, user=people["signatory"], password=PASSWORD,
                                           reason="Typo in the lens serial.")
    html = client.get(url).content.decode()  # the key of revision 0 shows every revision
    assert "superseded by revision 1" in html and amendment.sha256 in html
    response = client.post(url, {"pdf": SimpleUploadedFile("c.pdf", pdf, "application/pdf")})
    assert 'class="verdict-box warn" id="verdict"' in response.content.decode()  # amber: genuine, superseded
    assert "which revision 1 has superseded" in response.content.decode()

    response = client.get(reverse("reports:verify", args=["CAL-1999-0042"]))
    assert response.status_code == 404
    assert "No certificate CAL-1999-0042" in response.content.decode()
    assert 'class="verdict-box bad"' in response.content.decode()
    # a number typed in the verify page's form goes to that number's page
    response = client.get(reverse("reports:verify-number"), {"number": f" {issued.number.lower()} "})
    assert response.status_code == 302 and response["Location"] == reverse("reports:verify", args=[issued.number])
    assert 'name="number"' in client.get(reverse("reports:verify-number")).content.decode()


def test_the_workflow_through_the_pages(client, calibration, people):
    decided(calibration, people)
    client.force_login(people["tech"])
    response = client.post(reverse("reports:submit", args=[calibration.pk]), follow=True)
    assert "Submitted for review." in response.content.decode()
    client.force_login(people["reviewer"])
    client.post(reverse("reports:review", args=[calibration.pk]), {"decision": "accept", "comment": "ok"})
    client.force_login(people["signatory"])
    sign = reverse("reports:issue", args=[calibration.pk])
    response = client.post(sign, {"password": "wrong", **once()}, follow=True)
    assert "password is not right" in response.content.decode()
    response = client.post(sign, {"password": PASSWORD, **once()}, follow=True)
    certificate = Certificate.objects.get()
    assert f"Issued certificate {certificate.number}." in response.content.decode()
    response = client.get(reverse("reports:pdf", args=[certificate.number]))
    assert response.content == bytes(certificate.pdf)
    assert response["Content-Disposition"] == f'attachment; filename="{certificate.number}.pdf"'


def test_the_workflow_downloads_and_checks_are_in_the_audit_log(client, issued, people):
    from audit.log import verify
    from audit.models import AuditEvent

    services.certificate_amend(certificate=issued, user=people["signatory"], password=PASSWORD, reason="typo")
    client.force_login(people["tech"])
    client.get(reverse("reports:pdf", args=[issued.number]) + "?revision=0")
    client.post(reverse("reports:verify", args=[issued.number]),
                {"pdf": SimpleUploadedFile("c.pdf", bytes(issued.pdf), "application/pdf")})
    logged = list(AuditEvent.objects.order_by("id").values_list("kind", flat=True))
    for kind in ("submission", "review", "issue", "amendment", "download", "verification"):
        assert kind in logged, kind
    check = AuditEvent.objects.get(kind="verification")
    assert check.data == {"number": issued.number, "sha256": issued.sha256, "identical_to_revision": 0,
                          "address": "127.0.0.1"}
    assert verify() == []


def test_no_certificate_without_the_laboratorys_address(calibration, people, settings):
    from tests.factories import accepted

    calibration = accepted(calibration, people)
    settings.LAB_ADDRESS = "  "
    with pytest.raises(services.WorkflowError, match="laboratory's address is not set"):
        services.certificate_issue(calibration=calibration, user=people["signatory"], password=PASSWORD)
    assert calibration.certificates.count() == 0


def test_no_certificate_without_the_laboratorys_country(calibration, people, settings):
    """The signing ability refuses too (an amendment is refused by it, not by readiness)."""
    from reports import abilities
    from tests.factories import accepted

    calibration = accepted(calibration, people)
    settings.LAB_COUNTRY = "XX"
    assert "'XX' (LAB_COUNTRY) is not an ISO 3166-1 alpha-2" in abilities.sign(people["signatory"]).reason
    with pytest.raises(services.WorkflowError, match="ISO 3166-1 alpha-2"):
        services.certificate_issue(calibration=calibration, user=people["signatory"], password=PASSWORD)
    assert calibration.certificates.count() == 0
    settings.LAB_COUNTRY = "GB"
    assert abilities.sign(people["signatory"])


def test_an_empty_signing_password_is_refused_without_counting_as_a_failed_login(client, calibration, people):
    from audit.models import AuditEvent
    from tests.factories import accepted

    calibration = accepted(calibration, people)
    client.force_login(people["signatory"])
    failed = AuditEvent.objects.filter(kind=AuditEvent.Kind.LOGIN_FAILED).count()
    response = client.post(reverse("reports:issue", args=[calibration.pk]), {"password": "", **once()}, follow=True)
    assert "Type your password to sign." in response.content.decode()
    assert AuditEvent.objects.filter(kind=AuditEvent.Kind.LOGIN_FAILED).count() == failed
    assert calibration.certificates.count() == 0
    page = client.get(calibration.get_absolute_url()).content.decode()
    assert 'name="password" autocomplete="current-password" required' in page


def test_a_calibration_sent_back_reaches_its_technicians_dashboard(client, lab_setup, people):
    from reports import services as workflow_services
    from tests.factories import new_calibration as fresh

    calibration = decided(fresh(lab_setup, user=people["tech"]), people)
    workflow_services.calibration_submit(calibration=calibration, user=people["tech"])
    workflow_services.calibration_review(calibration=calibration, user=people["reviewer"], accept=False,
                                comment="Plate 1A: the III-IV table is the one of another plate.")
    client.force_login(people["tech"])
    response = client.get("/dashboard/")
    html = response.content.decode()
    assert [c.pk for c, _ in response.context["queues"]["sent_back"]] == [calibration.pk]
    assert "Sent back to you" in html and "the III-IV table is the one of another plate." in html
    assert 'title="waiting for you">1<' in html


def test_an_issue_posted_twice_makes_one_certificate(client, lab_setup, people):
    """The issue form's one-time token: a second request with it is told, not carried out again."""
    import re

    from reports.models import Certificate
    from tests.factories import PASSWORD as password
    from tests.factories import accepted as accept
    from tests.factories import new_calibration as fresh

    calibration = accept(fresh(lab_setup, user=people["tech"]), people)
    client.force_login(people["signatory"])
    page = client.get(calibration.get_absolute_url()).content.decode()
    token = re.search(r'name="once" value="([^"]+)"', page).group(1)
    assert 'data-busy="Signing and issuing…"' in page
    for _ in range(2):
        response = client.post(f"/calibrations/{calibration.pk}/issue/", {"password": password, "once": token},
                               follow=True)
    assert Certificate.objects.filter(calibration=calibration).count() == 1
    assert "That request was already received (pressed twice?)" in response.content.decode()
