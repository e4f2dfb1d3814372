"""The verify pages and ``verify_certificate`` against files built to stall them (issue #29, 1): checked in a
confined child, without pyHanko's difference analysis, each upload counted apart from page views."""

import io
import logging

import pytest
from django.core.files.uploadedfile import SimpleUploadedFile
from django.core.management import call_command
from django.urls import reverse

from common import confined
from tests.reports.hostile_files import nested_object_pdf

# One issued certificate for the module: its tests read its files and check altered copies, never changing them.
pytestmark = pytest.mark.usefixtures("certificate_world")


def test_a_pdf_whose_objects_fan_out_is_answered_changed_after_signing_and_logs_nothing(client, issued, caplog,
                                                                                     tmp_path):
    """2^24 paths from the catalogue to the object changed after signing: the difference analysis would
    never end; the verdict never needs it."""
    hostile = nested_object_pdf(24)
    assert len(hostile) < 10_000
    with caplog.at_level(logging.DEBUG):
        page = client.post(reverse("reports:verify-number"), {"pdf": SimpleUploadedFile("c.pdf", hostile)})
    text = page.content.decode()
    assert page.status_code == 200 and "Not genuine" in text and "Genuine." not in text
    assert "does not cover the whole file" in text and "does not chain to the laboratory" in text
    assert not [r for r in caplog.records if r.name.startswith(("pyhanko", "signxml"))]
    path = tmp_path / "hostile.pdf"
    path.write_bytes(hostile)
    out = io.StringIO()
    with pytest.raises(SystemExit) as exit_:
        call_command("verify_certificate", str(path), stdout=out)
    assert exit_.value.code == 1 and "NOT GENUINE" in out.getvalue()


def test_content_appended_after_the_signature_is_not_intact(client, issued):
    """The issued PDF with bytes after its end: its signature no longer covers the whole file."""
    for tail in (b"\n% appended\n", b"\n" + b" " * 100):
        page = client.post(reverse("reports:verify", args=[issued.number]),
                           {"pdf": SimpleUploadedFile("c.pdf", issued.pdf + tail)}).content.decode()
        assert "Not genuine" in page and "does not cover the whole file" in page, tail


def test_a_check_past_its_memory_limit_could_not_be_checked_and_the_next_is_answered(client, issued, settings):
    settings.FILE_CHECK_MEMORY_MB = 1  # less than the checker needs to start: its child runs out
    url = reverse("reports:verify", args=[issued.number])
    page = client.post(url, {"pdf": SimpleUploadedFile("c.pdf", issued.pdf)}).content.decode()
    assert "Could not be checked." in page and "more than 1 MB of memory" in page and "Genuine." not in page
    settings.FILE_CHECK_MEMORY_MB = 256
    page = client.post(url, {"pdf": SimpleUploadedFile("c.pdf", issued.pdf)}).content.decode()
    assert "Genuine." in page


def test_the_confined_child_stops_at_its_limits_and_answers_only_its_result():
    # the CPU limit, or on a loaded machine the wall clock's (1 s of CPU + 2 s) before it: a limit either way
    with pytest.raises(confined.Unchecked, match=r"more than 1 s of CPU time|took longer than 3 s"):
        confined.run("tests.confined_targets:spin", b"x", cpu_seconds=1)
    with pytest.raises(confined.Unchecked, match="more than 128 MB of memory"):
        confined.run("tests.confined_targets:hog", b"x", memory_bytes=128 * 2**20)
    assert confined.run("tests.confined_targets:echo", b"\x00\xff" * 10, key="v") == {
        "length": 20, "arguments": {"key": "v"}}


def test_uploads_to_check_have_their_own_limit_apart_from_page_views(client, issued, settings, monkeypatch):
    import datetime
    import types

    from accounts import throttling

    settings.VERIFY_UPLOADS_PER_MINUTE = 2
    # the middle of one minute's window, whatever the clock says (three posts could otherwise straddle two)
    middle = datetime.datetime.now(datetime.UTC).replace(second=30, microsecond=0)
    monkeypatch.setattr(throttling, "timezone", types.SimpleNamespace(now=lambda: middle))
    url = reverse("reports:verify", args=[issued.number])
    statuses = [client.post(url, {"pdf": SimpleUploadedFile("x.txt", b"nothing")}).status_code for _ in range(3)]
    assert statuses == [200, 200, 429]
    assert client.get(url).status_code == 200  # reading the certificate's page goes on
    page = client.post(reverse("reports:verify-number"), {"pdf": SimpleUploadedFile("x.txt", b"nothing")})
    assert page.status_code == 429


# -- the verdicts of the project's own verifier (issue #29, 2 and 3), through the page and the command --------

DS = "{http://www.w3.org/2000/09/xmldsig#}"
SI_VALUE = "{https://ptb.de/si}value"


def verdicts(client, issued, tmp_path, data: bytes, name: str = "c.xml") -> tuple[str, int, str]:
    """What the certificate's verify page and ``verify_certificate`` say of a file: (page, exit code, output)."""
    page = client.post(reverse("reports:verify", args=[issued.number]),
                       {"pdf": SimpleUploadedFile(name, data)}).content.decode()
    path = tmp_path / name
    path.write_bytes(data)
    out = io.StringIO()
    try:
        call_command("verify_certificate", str(path), stdout=out)
        code = 0
    except SystemExit as exit_:
        code = exit_.code
    return page, code, out.getvalue()


def dcc_tree(data: bytes):
    from lxml import etree

    return etree.fromstring(data)


def as_bytes(root) -> bytes:
    from lxml import etree

    return etree.tostring(root, xml_declaration=True, encoding="utf-8")


def test_a_dcc_with_a_comment_inside_a_value_is_not_genuine(client, issued, tmp_path):
    """C14N drops comments: lxml's .text of '1<!---->53.28…' reads '1', yet the signature still verifies."""
    text = issued.dcc.decode()
    at = text.index("<si:value>") + len("<si:value>")
    commented = (text[:at + 1] + "<!---->" + text[at + 1:]).encode()
    page, code, out = verdicts(client, issued, tmp_path, commented)
    assert "Not genuine" in page and "Genuine." not in page and "an XML comment" in page
    assert code == 1 and "NOT GENUINE" in out
    page, code, out = verdicts(client, issued, tmp_path, issued.dcc)  # the DCC as issued
    assert "Genuine." in page and code == 0 and f"GENUINE: revision 0 of {issued.number}" in out


@pytest.mark.parametrize("planted", ["administrativeData", "value"])
def test_a_dcc_with_content_planted_inside_its_signature_is_not_genuine(client, issued, tmp_path, planted):
    """The enveloped transform drops the whole signature element: what is planted there is unsigned."""
    from lxml import etree

    root = dcc_tree(issued.dcc)
    signature = root.find(f"{DS}Signature")
    holder = etree.SubElement(signature, f"{DS}Object")
    if planted == "value":
        etree.SubElement(holder, SI_VALUE).text = "999.999"
    else:
        holder.append(dcc_tree(issued.dcc).find("{https://ptb.de/dcc}administrativeData"))
    page, code, out = verdicts(client, issued, tmp_path, as_bytes(root))
    assert "Not genuine" in page and "inside the signature element (ds:Object)" in page
    assert code == 1 and "NOT GENUINE" in out


def test_a_second_signature_or_one_moved_is_refused(client, issued, tmp_path):
    import copy

    root = dcc_tree(issued.dcc)
    root.insert(0, copy.deepcopy(root.find(f"{DS}Signature")))
    page, code, _ = verdicts(client, issued, tmp_path, as_bytes(root))
    assert "2 signatures" in page and code == 1


def test_a_dcc_whose_signed_value_changed_is_broken(client, issued, tmp_path):
    root = dcc_tree(issued.dcc)
    value = root.find(f".//{SI_VALUE}")
    value.text = value.text.strip() + "9"  # one more digit
    page, code, out = verdicts(client, issued, tmp_path, as_bytes(root))
    assert "Not genuine" in page and "Signature: broken" in page and "changed after it was signed" in page
    assert code == 1 and "signature is broken" in out


def test_a_dcc_signed_by_a_self_made_certificate_in_the_laboratorys_name_is_not_ours(client, issued, tmp_path,
                                                                                    settings):
    from cryptography.hazmat.primitives.serialization import Encoding
    from signxml import XMLSigner, methods

    from tests.reports.hostile_files import self_made_key

    key, certificate = self_made_key(f"{settings.LAB_NAME} signer", settings.LAB_NAME)
    root = dcc_tree(issued.dcc)
    root.remove(root.find(f"{DS}Signature"))
    resigned = XMLSigner(method=methods.enveloped, signature_algorithm="ecdsa-sha256").sign(
        root, key=key, cert=[certificate.public_bytes(Encoding.PEM).decode()])
    page, code, out = verdicts(client, issued, tmp_path, as_bytes(resigned))
    assert "Not genuine" in page and "Signature: intact, not trusted" in page
    assert code == 1 and "not signed by this laboratory's key" in out


def test_a_pdf_signed_by_a_key_outside_the_trust_roots_is_not_ours_even_with_the_labs_certificate(
        client, issued, tmp_path, settings):
    from cryptography import x509

    from reports.pdf import _pdf
    from tests.reports.hostile_files import pdf_signer, self_made_key, sign

    lab = x509.load_pem_x509_certificates(open(settings.SIGNING_CHAIN_FILE, "rb").read())
    unsigned = _pdf("<html><body><p>Certificate</p></body></html>")
    for chain in ((), lab):  # alone, and embedding the laboratory's certificates beside its own
        forged = sign(unsigned, pdf_signer(*self_made_key(settings.LAB_NAME, settings.LAB_NAME), chain=chain))
        page, code, out = verdicts(client, issued, tmp_path, forged, "c.pdf")
        assert "Not genuine" in page and "not trusted" in page and "does not chain to the laboratory" in page
        assert code == 1 and "NOT GENUINE" in out


def test_an_incremental_update_that_changes_page_1_is_changed_after_signing(client, issued, tmp_path):
    from pyhanko.pdf_utils import generic
    from pyhanko.pdf_utils.incremental_writer import IncrementalPdfFileWriter

    update = IncrementalPdfFileWriter(io.BytesIO(issued.pdf))
    page_ref = update.find_page_for_modification(0)[0]
    page_1 = page_ref.get_object()
    page_1[generic.pdf_name("/MediaBox")] = generic.ArrayObject([generic.NumberObject(n) for n in (0, 0, 10, 10)])
    update.mark_update(page_ref)
    out = io.BytesIO()
    update.write(out)
    page, code, printed = verdicts(client, issued, tmp_path, out.getvalue(), "c.pdf")
    assert "Not genuine" in page and "does not cover the whole file" in page
    assert code == 1 and "NOT GENUINE" in printed


def test_a_signing_time_of_the_year_0_is_a_verdict_not_a_500(client, issued, tmp_path):
    """asn1crypto reads it; no datetime holds it (found by an outside tester)."""
    from tests.reports.hostile_files import year_zero_pdf

    page, code, out = verdicts(client, issued, tmp_path, year_zero_pdf(issued.pdf), "c.pdf")
    assert "Not genuine" in page and "a signing time no calendar holds" in page
    assert code == 1 and "NOT GENUINE" in out and "Traceback" not in out


def test_checks_at_once_are_capped_and_one_that_finds_no_slot_is_not_made(client, issued, monkeypatch, tmp_path):
    """A flood of hostile files costs at most FILE_CHECK_CONCURRENCY children, whatever the server processes
    (found by an outside tester: 30 uploads from 5 addresses made the genuine PDF wait 15 s)."""
    import fcntl

    monkeypatch.setattr(confined, "_SLOTS", tmp_path)
    monkeypatch.setattr(confined, "CONCURRENCY", 1)
    monkeypatch.setattr(confined, "QUEUE_SECONDS", 0.2)
    url = reverse("reports:verify", args=[issued.number])
    with open(tmp_path / "slot-0", "a") as busy:  # another process's check holds the only slot
        fcntl.flock(busy, fcntl.LOCK_EX)
        page = client.post(url, {"pdf": SimpleUploadedFile("c.pdf", issued.pdf)}).content.decode()
    assert "Could not be checked." in page and "checking other files" in page and "Genuine." not in page
    page = client.post(url, {"pdf": SimpleUploadedFile("c.pdf", issued.pdf)}).content.decode()
    assert "Genuine." in page


def test_a_dcc_saved_with_a_byte_order_mark_is_read_as_a_dcc_and_is_not_the_issued_file(client, issued, tmp_path):
    """An editor that saves the issued DCC adds a BOM: it is still a DCC (not "neither a PDF nor a DCC"), its
    signed content is the issued revision's, and its bytes are not the issued file's."""
    page, code, out = verdicts(client, issued, tmp_path, b"\xef\xbb\xbf" + issued.dcc)
    assert "neither a PDF nor" not in page + out
    assert "Genuine." not in page and code == 1
    assert f"revision 0 of {issued.number}" in page and "differs from what was issued" in page
