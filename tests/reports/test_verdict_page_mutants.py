"""The verdict on a file against the issued revisions (reports/selectors.py ``examination_verdict``) and the
verify page that gives it (reports/views.py ``verify``, ``_checked_upload``): each rule held by a test that
fails when the rule is broken (the mutants the other tests let through: scripts/mutate.py).

The examinations are made as the confined child makes them (reports/examination.py's dataclass), so that each
verdict is tested for the examination that leads to it; the page through the test client."""

import datetime

import pytest
from django.core.files.uploadedfile import SimpleUploadedFile
from django.urls import reverse

from audit.models import AuditEvent
from reports import services
from reports.examination import Examination
from reports.selectors import examination_verdict
from tests import factories

# One issued certificate for the module: its tests check the issued files and altered copies.
pytestmark = pytest.mark.usefixtures("certificate_world")

WHEN = datetime.datetime(2026, 3, 4, 5, 6, 7, tzinfo=datetime.UTC)


def pdf_of(certificate, **values) -> Examination:
    return Examination(**{"kind": "pdf", "sha256": certificate.sha256, "signed": True, "intact": True, "trusted": True,
                          "signer": "The Lab", "signed_at": WHEN, **values})


def test_the_issued_pdf_is_genuine_and_says_which_revision(issued):
    verdict = examination_verdict(pdf_of(issued))
    assert verdict.genuine and verdict.byte_identical and verdict.certificate == issued
    assert verdict.summary == f"revision 0 of {issued.number}"
    assert verdict.lines == [f"PDF, SHA-256 {issued.sha256}",
                             "Signature: intact, trusted (it chains to the laboratory's root); signed by The Lab on "
                             "2026-03-04 05:06:07 UTC",
                             f"Issued: byte-identical to revision 0 of {issued.number} (current)",
                             f"Its DCC: {issued.number}-rev0.dcc.xml, SHA-256 {issued.dcc_sha256} (attached to the "
                             "PDF as dcc.xml)"]
    assert examination_verdict(pdf_of(issued), issued.number).genuine


def test_the_issued_dcc_names_the_pdf_issued_with_it_and_a_revision_without_a_kept_dcc_names_none(issued):
    dcc = examination_verdict(pdf_of(issued, kind="dcc", sha256=issued.dcc_sha256))
    assert dcc.genuine and dcc.lines[-2:] == [
        f"Issued: byte-identical to revision 0 of {issued.number} (current)",
        f"Issued with: the PDF of revision 0 of {issued.number}, SHA-256 {issued.sha256}"]
    issued.dcc_sha256 = ""  # a revision issued before the DCC was kept (this test's savepoint)
    issued.save(update_fields=["dcc_sha256"])
    verdict = examination_verdict(pdf_of(issued))
    assert verdict.genuine and verdict.lines[-1] == f"Issued: byte-identical to revision 0 of {issued.number} (current)"


def test_a_revision_issued_before_signatures_is_genuine_by_its_bytes(issued):
    verdict = examination_verdict(pdf_of(issued, signed=False, intact=False, trusted=False))
    assert verdict.genuine and verdict.summary == f"revision 0 of {issued.number}"
    assert verdict.lines[:2] == [f"PDF, SHA-256 {issued.sha256}",
                                 f"Issued: byte-identical to revision 0 of {issued.number} (current)"]


def test_the_issued_bytes_with_a_broken_or_foreign_signature_are_not_genuine(issued):
    broken = examination_verdict(pdf_of(issued, intact=False, signer="", signed_at=None, problems=["p"]))
    assert not broken.genuine and broken.byte_identical
    assert broken.summary == "the PDF's signature is broken: it was changed after it was signed"
    assert broken.lines[1:3] == ["Signature: broken; it names an unnamed signer as signer", "Problem: p"]
    foreign = examination_verdict(pdf_of(issued, trusted=False, signed_at=None))
    assert not foreign.genuine and foreign.summary == "the PDF is not signed by this laboratory's key"
    assert foreign.lines[1] == "Signature: intact, not trusted; signed by The Lab"


def test_a_file_that_could_not_be_checked_is_not_genuine_even_with_the_issued_bytes(issued):
    verdict = examination_verdict(pdf_of(issued, unchecked="its check ran out"))
    assert not verdict.genuine and verdict.summary == "the PDF could not be checked: its check ran out"
    unsigned = examination_verdict(pdf_of(issued, signed=False, unchecked="its check ran out"))
    assert not unsigned.genuine


def test_a_file_of_another_number_is_not_genuine_on_this_numbers_page(issued):
    verdict = examination_verdict(pdf_of(issued), "CAL-1999-0001")
    assert not verdict.genuine and verdict.certificate == issued
    assert verdict.summary == f"the file is a revision of {issued.number}, not of CAL-1999-0001"


def test_a_dcc_is_looked_up_by_its_own_hash(issued):
    found = Examination(kind="dcc", sha256=issued.dcc_sha256, signed=True, intact=True, trusted=True, signer="S",
                        number=issued.number, revision=0)
    verdict = examination_verdict(found)
    assert verdict.genuine and verdict.byte_identical and verdict.lines[0] == f"DCC (XML), SHA-256 {issued.dcc_sha256}"
    as_pdf = examination_verdict(Examination(kind="pdf", sha256=issued.dcc_sha256, signed=True, intact=True,
                                             trusted=True))
    assert not as_pdf.genuine and as_pdf.certificate is None


def test_a_dcc_whose_signed_content_is_issued_but_whose_bytes_differ_is_named_not_genuine(issued):
    found = Examination(kind="dcc", sha256="0" * 64, signed=True, intact=True, trusted=True, signer="S",
                        number=issued.number, revision=0)
    verdict = examination_verdict(found)
    assert not verdict.genuine and not verdict.byte_identical and verdict.certificate == issued
    assert verdict.summary == (f"the signed content is revision 0 of {issued.number}; this file differs from what "
                               "was issued")
    assert verdict.lines[-1] == (f"Issued: its signed content is revision 0 of {issued.number}, but its bytes are "
                                 "not those issued")
    for untrusted in ({"trusted": False}, {"intact": False}, {"revision": 7}, {"kind": "pdf"}):
        other = examination_verdict(Examination(**{**found.__dict__, "problems": [], **untrusted}))
        assert other.certificate is None and not other.genuine, untrusted


def test_a_file_this_laboratory_never_issued(issued):
    for kind, said in (("pdf", "PDF"), ("", "file")):
        verdict = examination_verdict(Examination(kind=kind, sha256="1" * 64))
        assert not verdict.genuine and verdict.certificate is None and not verdict.byte_identical
        assert verdict.summary == f"the {said} is not a certificate this laboratory issued"
        assert verdict.lines == [f"{said}, SHA-256 {'1' * 64}", "Issued: not a revision this laboratory issued"]
    nothing = examination_verdict(Examination(kind="", sha256=issued.sha256))  # neither kind: never looked up
    assert nothing.certificate is None and not nothing.genuine


def test_a_superseded_revision_is_genuine_and_says_by_which(issued, people):
    services.certificate_amend(certificate=issued, user=people["signatory"], password=factories.PASSWORD,
                               reason="The customer's address was misspelt.")
    issued.refresh_from_db()
    verdict = examination_verdict(pdf_of(issued))
    assert verdict.genuine and verdict.summary == f"revision 0 of {issued.number}, superseded by revision 1"
    assert verdict.lines[-2] == f"Issued: byte-identical to revision 0 of {issued.number} (superseded)"


# -- the page -----------------------------------------------------------------------------------------------

def test_the_page_checks_a_file_up_to_20_mib_and_records_each_check(client, issued, settings):
    """Whatever the site's own limit on a request (config/security.py; raised here), no file over 20 MiB is
    examined."""
    settings.MAX_ANONYMOUS_REQUEST_BYTES = 32 * 1024 * 1024
    url = reverse("reports:verify", args=[issued.number])
    events = AuditEvent.objects.filter(kind="verification")
    page = client.post(url, {"pdf": SimpleUploadedFile("c.pdf", bytes(issued.pdf))}).content.decode()
    assert "Genuine." in page
    event = events.latest("id")
    assert event.data["number"] == issued.number and event.data["identical_to_revision"] == 0
    assert event.data["sha256"] == issued.sha256
    page = client.post(url, {"pdf": SimpleUploadedFile("c.bin", b" " * (20 * 1024 * 1024))}).content.decode()
    assert "larger than any certificate" not in page and "neither a PDF nor" in page
    assert events.latest("id").data["identical_to_revision"] is None
    count = events.count()
    page = client.post(url, {"pdf": SimpleUploadedFile("c.bin", b" " * (20 * 1024 * 1024 + 1))}).content.decode()
    assert "That file is larger than any certificate." in page and events.count() == count
    page = client.post(url, {}).content.decode()
    assert "Choose the PDF or DCC file to check." in page and events.count() == count


def test_a_file_checked_without_a_number_is_recorded_under_the_number_it_is(client, issued):
    page = client.post(reverse("reports:verify-number"), {"pdf": SimpleUploadedFile("c.pdf", bytes(issued.pdf))})
    assert "Genuine." in page.content.decode()
    event = AuditEvent.objects.filter(kind="verification").latest("id")
    assert event.data["number"] == issued.number and event.data["identical_to_revision"] == 0
    client.post(reverse("reports:verify-number"), {"pdf": SimpleUploadedFile("x.txt", b"nothing")})
    assert AuditEvent.objects.filter(kind="verification").latest("id").data["number"] == ""


def test_the_certificates_details_need_the_key_of_one_of_its_revisions(client, issued):
    url = reverse("reports:verify", args=[issued.number])
    assert "4711" not in client.get(url + "?key=").content.decode()
    assert "4711" not in client.get(url + f"?key={issued.verification_key[:-1]}").content.decode()
    keyed = client.get(url + f"?key={issued.verification_key}")
    assert keyed.status_code == 200 and "4711" in keyed.content.decode()
    assert keyed.context["keyed_revision"] == issued and keyed.context["key"] == issued.verification_key
    assert client.get(url + "?key=guess").context["key"] == ""
    missing = client.post(reverse("reports:verify", args=["CAL-1999-0001"]),
                          {"pdf": SimpleUploadedFile("c.pdf", bytes(issued.pdf))})
    assert missing.status_code == 404 and missing.context["checked"] is None


def test_a_throttled_page_says_so_and_no_verdict_on_the_number(client, db, settings):
    """Past its rate the page answers 429 and says why: not "Not issued by this laboratory", which would tell a
    customer that a genuine certificate is a forgery."""
    settings.VERIFY_RATE_PER_MINUTE = 0
    page = client.get(reverse("reports:verify", args=["CAL-2026-0001"]))
    text = page.content.decode()
    assert page.status_code == 429 and "Too many verifications from your address in the last minute" in text
    assert "Not issued by this laboratory" not in text
