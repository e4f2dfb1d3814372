"""The third outside tester's files (tests/reports/outsider_pdfs_3.py): the issued certificate with page 1 made to
read another calibrated focal length for poppler by cross-reference tricks, under a trusted document timestamp
of the laboratory's own authority. A correct app never calls one intact: each is "added after signing" (or
otherwise refused) by ``signing.examine`` and on the verify page, which answers 200."""
import html
import re
import subprocess

import pytest
from django.core.files.uploadedfile import SimpleUploadedFile
from django.urls import reverse

from reports import signing
from tests.reports import outsider_pdfs_3

pytestmark = pytest.mark.usefixtures("certificate_world")

CASES = {"startxref_after_eof": "a cross-reference table where an update has objects or its end",
         "objstm_first_offset": "an object stream",
         "duplicate_xref_entry": "a cross-reference table where an update has objects or its end",
         "wide_xref_type_field": "a cross-reference stream's /W other than [1 n m]",
         "trailer_without_root": "no /Root in the trailer",
         "startxref_zero_after_eof": "where an update has objects or its end (startxref, %%EOF)",
         "unreferenced_stream": "an object the document does not refer to",
         "unreferenced_cycle": "an object the document does not refer to",
         # pyHanko follows the /Prev: the issued timestamp's widget is gone from its view, said before the layout
         "prev_skips_a_revision": "an added entry in /Annots that is not a document timestamp",
         "xref_length_one_long": "a cross-reference stream whose data is not its /Index"}


def poppler_page_one(data: bytes, tmp_path) -> str:
    path = tmp_path / "p.pdf"
    path.write_bytes(data)
    done = subprocess.run(["pdftotext", "-f", "1", "-l", "1", "-layout", str(path), "-"], capture_output=True,
                          timeout=60)
    return done.stdout.decode(errors="replace")


def cfl_line(text: str) -> str:
    return next((line.split("mean curve")[-1].split()[0] for line in text.splitlines()
                 if "focal length (CFL)" in line), "(no CFL line)")


@pytest.mark.parametrize("attack, said", CASES.items())
def test_a_file_poppler_reads_otherwise_is_not_intact(issued, client, attack, said, tmp_path):
    data = getattr(outsider_pdfs_3, attack)(bytes(issued.pdf), signing.timestamper())
    shown, issued_shown = cfl_line(poppler_page_one(data, tmp_path)), cfl_line(poppler_page_one(issued.pdf, tmp_path))
    found = signing.examine(data)
    reason, said = said, f"{attack}: poppler shows CFL {shown} (issued: {issued_shown}); the app: {found.problems}"
    response = client.post(reverse("reports:verify", args=[issued.number]), {"pdf": SimpleUploadedFile("c.pdf", data)})
    assert response.status_code == 200, said
    page = html.unescape(" ".join(response.content.decode().split()))
    said += " | the page: " + " / ".join(re.findall(r"(?:Signature|Document timestamp|Issued): [^<]{0,90}", page))
    assert "Not genuine" in page and "Genuine." not in page, said
    assert not found.genuine_signature, said
    assert not found.intact and "Signature: intact" not in page, said
    assert "the signature does not cover the whole file: something was added after signing" in found.problems, said
    assert any(p.startswith("after the signature the file was given") and reason in p for p in found.problems), said


DCC_CASES = ["dcc_attribute_in_unsigned_properties", "dcc_encoding_of_the_timestamp", "dcc_mime_type_of_the_object",
             "dcc_text_in_signature_value", "dcc_unused_bits_in_signature_value",
             "dcc_namespace_on_unsigned_properties"]


@pytest.mark.parametrize("attack", DCC_CASES)
def test_unsigned_content_inside_the_dcc_signature_is_refused(issued, client, attack):
    xml = bytes(issued.dcc)
    data = getattr(outsider_pdfs_3, attack)(xml, signing.timestamper())
    assert data != xml
    found = signing.examine(data)
    said = f"{attack}: the app: intact={found.intact} trusted={found.trusted} level={found.level} {found.problems}"
    response = client.post(reverse("reports:verify", args=[issued.number]), {"pdf": SimpleUploadedFile("c.xml", data)})
    assert response.status_code == 200, said
    page = html.unescape(" ".join(response.content.decode().split()))
    assert "Genuine." not in page, said
    assert not found.intact and "Signature: intact" not in page, said


@pytest.mark.parametrize("attack", ["unsorted_xref_index", "prev_loop"])
def test_a_file_that_stops_the_reader_gets_a_verdict(issued, client, attack):
    data = getattr(outsider_pdfs_3, attack)(bytes(issued.pdf), signing.timestamper())
    found = signing.examine(data)
    response = client.post(reverse("reports:verify", args=[issued.number]), {"pdf": SimpleUploadedFile("c.pdf", data)})
    page = html.unescape(" ".join(response.content.decode().split()))
    said = f"{attack}: {found.unchecked!r} {found.problems}"
    assert response.status_code == 200 and "Not genuine" in page or "Could not be checked" in page, said
    assert "Traceback" not in page and "Signature: intact" not in page and not found.genuine_signature, said


def test_a_file_that_stops_the_reader_on_an_assert_is_called_unreadable(issued):
    """pyHanko's xref stream reader ends on ``assert`` for an /Index out of order: a reading error like any
    other, "the PDF cannot be read", not "could not be checked: its check stopped (AssertionError)" (as if the
    server were busy)."""
    found = signing.examine(outsider_pdfs_3.unsorted_xref_index(bytes(issued.pdf), signing.timestamper()))
    assert not found.unchecked and any("cannot be read" in p for p in found.problems), (found.unchecked,
                                                                                        found.problems)


def test_the_control_a_timestamp_revision_written_by_hand_is_intact(issued, tmp_path):
    """The builders' own document timestamp revision, with no trick: B-LTA, and poppler shows the issued CFL."""
    data = outsider_pdfs_3.plain_timestamp_revision(bytes(issued.pdf), signing.timestamper())
    found = signing.examine(data)
    assert found.intact and found.trusted and found.level == "B-LTA" and found.problems == [], found.problems
    assert cfl_line(poppler_page_one(data, tmp_path)) == cfl_line(poppler_page_one(issued.pdf, tmp_path)) == "153.288"


def test_a_replayed_document_timestamp_vouches_for_nothing_added_after_it(issued):
    """The issued document timestamp's token and byte range in a new timestamp field: intact and trusted over
    the file to the end of its revision, but what follows that revision is not validation data (the form and
    page 1 grew a field): not covered, not intact."""
    found = signing.examine(outsider_pdfs_3.replayed_document_timestamp(bytes(issued.pdf), signing.timestamper()))
    assert not found.intact and found.archived_at is None, found.problems
    assert "the document timestamp over the file is not intact or not from a trusted timestamp authority" \
        in found.problems, found.problems


def test_after_the_last_document_timestamp_only_validation_data_may_follow(issued):
    """An update after the issued document timestamp that grows page 1 (an invisible widget no form lists): the
    timestamp covers its revision, not what follows, which is not validation data: not intact."""
    found = signing.examine(outsider_pdfs_3.widget_after_the_timestamp(bytes(issued.pdf), signing.timestamper()))
    assert not found.intact and found.archived_at is None, found.problems


def test_a_certificate_added_to_the_document_timestamps_token_is_refused(issued):
    """The last document timestamp's token is covered by nothing: a certificate added to it (a message as its
    subject) leaves it verifying, and is refused as not its authority's."""
    found = signing.examine(outsider_pdfs_3.certificate_in_the_document_timestamp(bytes(issued.pdf),
                                                                                   signing.timestamper()))
    assert not found.intact and found.archived_at is None, found.problems
    assert "the document timestamp holds a certificate in a timestamp's token outside its authority's chain" \
        in found.problems, found.problems
