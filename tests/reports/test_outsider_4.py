"""The fourth outside tester's files (tests/reports/outsider_pdfs_4.py). Each test asserts what a correct app
does: a PDF that poppler shows otherwise than pyHanko reads it (page 1's calibrated focal length 153.333 instead
of the issued 153.288), under a trusted document timestamp of the laboratory's own authority, is not intact
(the verify page: no "Signature: intact"); a file pyHanko stops on, which a desktop reads, gets a verdict, not
"could not be checked"; a DCC with unsigned text inside its signature is not intact; a legitimate pyHanko
renewal stays intact."""
import html
import re

import pytest
from django.core.files.uploadedfile import SimpleUploadedFile
from django.urls import reverse

from reports import signing
from tests.reports import outsider_pdfs_4
from tests.reports.test_outsider_3 import cfl_line, poppler_page_one

pytestmark = pytest.mark.usefixtures("certificate_world")

NOT_WHOLE = "the signature does not cover the whole file: something was added after signing"

# the builders whose file poppler shows with another calibrated focal length than pyHanko reads
SHOWN_OTHERWISE = ["hex_comment_page_contents",      # a comment inside a hex string: pyHanko skips it, poppler not
                   "hex_comment_widget_appearance",  # the same in a widget's /TU: a page-sized appearance
                   "hex_comment_catalog_pages",       # the same in a direct /DSS: the catalog gets another /Pages
                   "dictionary_closed_by_one_angle",  # "<< ... >" + LF: pyHanko ends the page, poppler reads on
                   "huge_xref_size",                  # /Size 100000000: poppler rebuilds the xref by scanning
                   "vertical_tab_in_root"]            # /Root N\v0\vR: a reference to pyHanko, a number to poppler


REASONS = dict.fromkeys(SHOWN_OTHERWISE, "syntax other readers read otherwise at offset") | {
    "huge_xref_size": "a cross-reference stream whose /Size is not one past its highest object"}


def _page(client, issued, data: bytes, name: str):
    response = client.post(reverse("reports:verify", args=[issued.number]), {"pdf": SimpleUploadedFile(name, data)})
    return response, html.unescape(" ".join(response.content.decode().split()))


def _said(page: str) -> str:
    return " / ".join(re.findall(r"(?:Signature|Document timestamp|Issued|Could not be checked)[^<]{0,90}", page))


@pytest.mark.parametrize("attack", SHOWN_OTHERWISE)
def test_a_file_poppler_reads_otherwise_is_not_intact(issued, client, attack, tmp_path):
    data = getattr(outsider_pdfs_4, attack)(bytes(issued.pdf), signing.timestamper())
    text = poppler_page_one(data, tmp_path)
    shown = cfl_line(text)
    found = signing.examine(data)
    said = (f"{attack}: poppler shows CFL {shown} (issued: 153.288); the app: intact={found.intact} "
            f"trusted={found.trusted} level={found.level} {found.problems}")
    # the builder's premise: a viewer shows the forged figure (on the CFL line; for the widget's appearance,
    # drawn over the page on a white ground, in the text on the line below the hidden issued one)
    assert shown == "153.333" or "153.333" in text and attack == "hex_comment_widget_appearance", said
    response, page = _page(client, issued, data, "c.pdf")
    assert response.status_code == 200, said
    said += " | the page: " + _said(page)
    assert not found.intact and not found.genuine_signature, said
    assert NOT_WHOLE in found.problems, said
    assert any(p.startswith("after the signature the file was given") and REASONS[attack] in p
               for p in found.problems), said
    assert "Not genuine" in page and "Genuine." not in page and "Signature: intact" not in page, said


@pytest.mark.parametrize("attack", ["two_dots_in_a_number", "lzw_crl_in_the_dss"])
def test_a_file_a_desktop_reads_gets_a_verdict_not_could_not_be_checked(issued, client, attack, tmp_path):
    data = getattr(outsider_pdfs_4, attack)(bytes(issued.pdf), signing.timestamper())
    shown = cfl_line(poppler_page_one(data, tmp_path))
    found = signing.examine(data)
    said = f"{attack}: poppler shows CFL {shown}; the app: unchecked={found.unchecked!r} {found.problems}"
    assert shown == "153.288", said  # a desktop reads it
    response, page = _page(client, issued, data, "c.pdf")
    assert response.status_code == 200 and "Traceback" not in page, said
    said += " | the page: " + _said(page)
    assert not found.unchecked, said
    unread = {"two_dots_in_a_number": "a number that is not one",
              "lzw_crl_in_the_dss": "Stream filter '/LZWDecode' is not supported."}[attack]
    assert f"the PDF cannot be read ({unread})" in found.problems, said
    assert "Could not be checked" not in page and "Signature: intact" not in page, said


def test_unicode_space_in_the_dcc_signatures_mixed_content_is_unsigned_content(issued, client):
    """Text of no-break, em, ideographic spaces and line separators (not XML white space: characters) in
    ds:Object and the signature timestamp's ds:CanonicalizationMethod: nothing signs it."""
    data = outsider_pdfs_4.dcc_unicode_space_in_mixed_content(bytes(issued.dcc), signing.timestamper())
    found = signing.examine(data)
    said = f"the app: intact={found.intact} trusted={found.trusted} level={found.level} {found.problems}"
    response, page = _page(client, issued, data, "c.xml")
    assert response.status_code == 200, said
    assert not found.intact and "Genuine." not in page and "Signature: intact" not in page, said
    assert any("the DCC holds what its signature does not cover" in p for p in found.problems), said


@pytest.mark.parametrize("attack", ["dcc_unicode_space_in_signature", "dcc_no_break_space_in_timestamp"])
def test_unicode_space_elsewhere_in_the_dcc_signature_is_refused(issued, attack):
    """Controls (held): in an element-only type the schema finds it; in base64 the strict decoding does."""
    found = signing.examine(getattr(outsider_pdfs_4, attack)(bytes(issued.dcc), signing.timestamper()))
    assert not found.intact and found.problems, found.problems


def test_two_pyhanko_document_timestamps_stay_intact(issued, client, tmp_path):
    """A legitimate renewal: pyHanko's PdfTimeStamper twice over the issued file. (The page calls any renewed
    file "Not genuine ... not a revision this laboratory issued": genuine there means the issued bytes.)"""
    data = outsider_pdfs_4.two_pyhanko_document_timestamps(bytes(issued.pdf), signing.timestamper())
    found = signing.examine(data)
    assert found.intact and found.trusted and found.level == "B-LTA" and found.problems == [], found.problems
    response, page = _page(client, issued, data, "c.pdf")
    assert response.status_code == 200 and "Signature: intact, trusted" in page and "(PAdES-B-LTA)" in page, \
        _said(page)
    assert cfl_line(poppler_page_one(data, tmp_path)) == "153.288"


def test_words_in_the_dcc_signatures_id_are_unsigned_content(issued):
    """ds:Signature's Id (and the Target and timestamp Id that must match it) made to read a message: no digest
    covers them; an Id is allowed "as signxml writes it" (SignXMLSignature and hexadecimal digits), not any."""
    data = outsider_pdfs_4.dcc_words_in_the_signature_id(bytes(issued.dcc), signing.timestamper())
    found = signing.examine(data)
    assert not found.intact, f"intact={found.intact} level={found.level} {found.problems}"



def test_pyhankos_own_archival_chain_update_stays_intact(issued, client):
    """pyHanko's update_archival_timestamp_chain (the renewal its documentation gives): a /DSS with /VRI, a
    document timestamp, then the new timestamp's /VRI in an update of validation data after it: intact and
    B-LTA, archived at the new timestamp's time."""
    data = outsider_pdfs_4.pyhanko_archival_chain_update(bytes(issued.pdf), signing.timestamper())
    found = signing.examine(data)
    said = f"intact={found.intact} trusted={found.trusted} level={found.level} {found.problems}"
    assert found.intact and found.trusted and found.level == "B-LTA" and found.problems == [], said
    assert found.archived_at > signing.examine(bytes(issued.pdf)).archived_at, said
