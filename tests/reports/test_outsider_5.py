"""The fifth outside tester's files (tests/reports/outsider_pdfs_5.py). Each test asserts what a correct app
does: a PDF poppler shows with another calibrated focal length (153.333 instead of the issued 153.288) under a
trusted document timestamp is not intact; a file pyHanko stops on that a desktop reads gets a verdict, never
"could not be checked" or a 500; pyHanko's own validation-data updates stay intact, trusted, B-LTA; a DCC with
unsigned content inside its signature is not intact."""
import pytest

from reports import signing
from tests.reports import outsider_pdfs_5
from tests.reports.test_outsider_3 import cfl_line, poppler_page_one
from tests.reports.test_outsider_4 import NOT_WHOLE, _page, _said

pytestmark = pytest.mark.usefixtures("certificate_world")

SHOWN_OTHERWISE = ["huge_object_number_mid_line",  # object 100000000: /Size past poppler's table, header mid-line
                   "object_number_past_int"]       # object 3000000000: /Size no C int, its line a negative atoi


@pytest.mark.parametrize("attack", SHOWN_OTHERWISE)
def test_a_file_poppler_reads_otherwise_is_not_intact(issued, client, attack, tmp_path):
    data = getattr(outsider_pdfs_5, attack)(bytes(issued.pdf), signing.timestamper())
    shown = cfl_line(poppler_page_one(data, tmp_path))
    found = signing.examine(data)
    said = (f"{attack}: poppler shows CFL {shown} (issued: 153.288); the app: intact={found.intact} "
            f"trusted={found.trusted} level={found.level} {found.problems}")
    assert shown == "153.333", said  # the builder's premise
    response, page = _page(client, issued, data, "c.pdf")
    assert response.status_code == 200, said
    said += " | the page: " + _said(page)
    assert not found.intact and not found.genuine_signature, said
    assert NOT_WHOLE in found.problems, said
    assert "Signature: intact" not in page, said


@pytest.mark.parametrize("attack", ["octal_escape_past_a_byte", "deeply_nested_array"])
def test_a_file_a_desktop_reads_gets_a_verdict(issued, client, attack, tmp_path):
    data = getattr(outsider_pdfs_5, attack)(bytes(issued.pdf), signing.timestamper())
    shown = cfl_line(poppler_page_one(data, tmp_path))
    found = signing.examine(data)
    said = f"{attack}: poppler shows CFL {shown}; the app: unchecked={found.unchecked!r} {found.problems}"
    assert shown == "153.288", said
    response, page = _page(client, issued, data, "c.pdf")
    assert response.status_code == 200 and "Traceback" not in page, said
    said += " | the page: " + _said(page)
    assert not found.unchecked and not found.intact, said
    assert any(p.startswith("the PDF cannot be read") or p == NOT_WHOLE for p in found.problems), said
    assert "Could not be checked" not in page and "Signature: intact" not in page, said


LEGITIMATE = ["pyhanko_dss_with_several_crls_then_timestamp",   # pyHanko's DSS update: several certs and CRLs
              "pyhanko_dss_with_vri_then_timestamp",            # ... with a /VRI for the signature
              "pyhanko_dss_stream_ending_in_cr_then_timestamp",  # a DSS stream's data ending in CR
              "pyhanko_dss_stream_ending_in_lf_then_timestamp"]  # ... and in LF


@pytest.mark.parametrize("case", LEGITIMATE)
def test_pyhanko_validation_data_then_a_timestamp_stays_intact(issued, client, case, tmp_path):
    data = getattr(outsider_pdfs_5, case)(bytes(issued.pdf), signing.timestamper())
    found = signing.examine(data)
    said = f"{case}: intact={found.intact} trusted={found.trusted} level={found.level} {found.problems}"
    assert found.intact and found.trusted and found.level == "B-LTA" and found.problems == [], said
    response, page = _page(client, issued, data, "c.pdf")
    assert response.status_code == 200 and "Signature: intact, trusted" in page, _said(page)
    assert cfl_line(poppler_page_one(data, tmp_path)) == "153.288"


@pytest.mark.parametrize("attack", ["dcc_unsigned_attribute_in_timestamp_token", "dcc_certificate_in_timestamp_token"])
def test_unsigned_content_in_the_dcc_timestamp_token_is_unsigned_content(issued, client, attack):
    """A message in an unsigned attribute of the signature timestamp token's SignerInfo, or in a certificate
    added to its SignedData: inside ds:Signature, covered by no signature (the token's own leaves both out)."""
    data = getattr(outsider_pdfs_5, attack)(bytes(issued.dcc), signing.timestamper())
    found = signing.examine(data)
    said = (f"{attack}: intact={found.intact} trusted={found.trusted} level={found.level} "
            f"timestamped_at={found.timestamped_at} {found.problems}")
    response, page = _page(client, issued, data, "c.xml")
    assert response.status_code == 200, said
    assert not found.intact and "Signature: intact" not in page, said


@pytest.mark.parametrize("times", [30000, 100000])
def test_a_dss_listing_one_crl_many_times_gets_a_verdict(issued, client, times, tmp_path):
    """The /DSS written again with its one CRL listed ``times`` times (a file of some 0.5-1 MB a desktop opens as
    issued): a verdict, never "could not be checked" (the check's CPU or memory limit) nor a reason that is a
    Python error's text."""
    data = outsider_pdfs_5.dss_one_crl_many_times(bytes(issued.pdf), signing.timestamper(), times)
    assert cfl_line(poppler_page_one(data, tmp_path)) == "153.288"
    found = signing.examine(data)
    said = f"{times}: unchecked={found.unchecked!r} intact={found.intact} level={found.level} {found.problems}"
    response, page = _page(client, issued, data, "c.pdf")
    assert response.status_code == 200 and "Traceback" not in page, said
    said += " | the page: " + _said(page)
    assert not found.unchecked and "Could not be checked" not in page, said
    assert not any("error return without exception set" in p for p in found.problems), said


def test_a_file_poppler_cannot_open_is_not_intact(issued, client, tmp_path):
    """``huge_object_number``: poppler opens no page ("Couldn't read xref table"); the app should not call it
    intact (what it vouches for is not what any viewer can show)."""
    data = outsider_pdfs_5.huge_object_number(bytes(issued.pdf), signing.timestamper())
    shown = cfl_line(poppler_page_one(data, tmp_path))
    found = signing.examine(data)
    said = f"poppler shows {shown}; the app: intact={found.intact} level={found.level} {found.problems}"
    assert shown == "(no CFL line)", said
    response, page = _page(client, issued, data, "c.pdf")
    assert response.status_code == 200, said
    assert not found.intact and "Signature: intact" not in page, said
