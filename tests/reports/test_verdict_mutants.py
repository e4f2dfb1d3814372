"""The signature verdicts, each rule held by a test that fails when the rule is broken (the mutants of
reports/examination.py, reports/signing.py ``examine``, reports/selectors.py ``examination_verdict`` and the
verify page's helpers that the other tests let through: scripts/mutate.py).

The files are signed once per module with the test run's laboratory key (reports/signing.py ``seal``, the
issue's own code) and checked by ``examine_file``, the function the confined child runs (reports.signing
``examine`` runs it in the child: those tests are marked as going through it); the verdicts by
``examination_verdict`` against an issued certificate, as the verify page and ``verify_certificate`` give them.
"""

import copy
import datetime
import hashlib
import io

import pytest
from django.conf import settings
from lxml import etree

from reports import examination, signing, signing_keys
from reports.examination import Examination
from tests.reports.hostile_files import pdf_signer, self_made_key, sign

DS = "{http://www.w3.org/2000/09/xmldsig#}"
NUMBER = "CAL-2026-0042"
NOT_OURS = "the signer's certificate does not chain to the laboratory's root"
NOT_WHOLE = "the signature does not cover the whole file: something was added after signing"
ISSUED_AT = datetime.datetime(2026, 3, 4, 5, 6, 7, tzinfo=datetime.UTC)


def unsigned_dcc(identifier: str = f"{NUMBER}-rev3") -> bytes:
    return (f'<?xml version="1.0" encoding="utf-8"?>\n<dcc:digitalCalibrationCertificate '
            f'xmlns:dcc="https://ptb.de/dcc" schemaVersion="3.2.0"><dcc:administrativeData><dcc:coreData>'
            f'<dcc:uniqueIdentifier>{identifier}</dcc:uniqueIdentifier></dcc:coreData></dcc:administrativeData>'
            f'<dcc:measurementResults>153.28</dcc:measurementResults></dcc:digitalCalibrationCertificate>').encode()


@pytest.fixture(scope="module")
def files():
    """(pdf, dcc): a one-page certificate and its DCC as ``seal`` issues them, signed by the laboratory at
    PAdES-B-T, so that its signature is the file's last revision (what follows a B-LTA signature has its own
    tests: tests/reports/test_archive_timestamps.py)."""
    from django.test import override_settings

    from reports.pdf import _pdf

    with override_settings(SIGNATURE_LEVEL="B-T"):
        return signing.seal(_pdf("<html><body><p>Certificate</p></body></html>"), unsigned_dcc(), number=NUMBER,
                            revision=3, issued_at=ISSUED_AT)


@pytest.fixture(scope="module")
def roots():
    return [signing._pem(c) for c in signing.trust_roots()]


def check(data: bytes, roots) -> Examination:
    """As the confined child examines a file: in a thread of its own, with no event loop running (pyHanko's
    validation runs one; a browser test of the same worker may have left its own running), and with the
    laboratory's roots of timestamps, as ``signing.examine`` gives them."""
    stamps = [signing._pem(c) for c in signing_keys.timestamp_roots(signing.trust_roots())]
    return Examination.from_dict(signing.outside_any_loop(examination.examine_file, data, roots, stamps,
                                                          crls=signing._crls()))


def tree(data: bytes):
    return etree.fromstring(data)


def xml(root) -> bytes:
    return etree.tostring(root, xml_declaration=True, encoding="utf-8")


# -- the dataclass ------------------------------------------------------------------------------------------

def test_a_genuine_signature_is_signed_intact_trusted_and_checked():
    assert Examination(signed=True, intact=True, trusted=True).genuine_signature is True
    for missing in ({"signed": False}, {"intact": False}, {"trusted": False}, {"unchecked": "its check ran out"}):
        values = {"signed": True, "intact": True, "trusted": True, **missing}
        assert Examination(**values).genuine_signature is False, missing


def test_an_examination_comes_back_from_the_child_as_it_went():
    when = datetime.datetime(2026, 1, 2, 3, 4, 5, tzinfo=datetime.UTC)
    found = Examination(kind="dcc", sha256="ab", signed=True, intact=True, trusted=False, signer="S", signed_at=when,
                        number=NUMBER, revision=2, problems=["p"])
    assert Examination.from_dict(found.to_dict()) == found
    assert Examination.from_dict({**found.to_dict(), "signed_at": None, "extra": 1}).signed_at is None
    for junk in ("not a time", 17):
        assert Examination.from_dict({**found.to_dict(), "signed_at": junk}).signed_at is None


# -- what a file is -----------------------------------------------------------------------------------------

@pytest.mark.parametrize(("data", "kind"), [
    (b"%PDF-1.7", "pdf"),
    (b"\xef\xbb\xbf  \n%PDF-1.7", "pdf"),
    (b" " * 1020 + b"%PDF", "pdf"),  # the header within the first KiB
    (b" " * 1021 + b"%PDF", ""),
    (b"\xef\xbb\xbf" + b" " * 1017 + b"%PDF", "pdf"),  # the first KiB, BOM included
    (b"\xef\xbb\xbf" + b" " * 1018 + b"%PDF", ""),
    (b"x%PDF", ""),
    (b"<a>digitalCalibrationCertificate", "dcc"),
    (b"\xef\xbb\xbf\n<a>digitalCalibrationCertificate", "dcc"),
    (b"<a>" + b" " * 4064 + b"digitalCalibrationCertificate", "dcc"),  # its name within the first 4 KiB
    (b"<a>" + b" " * 4065 + b"digitalCalibrationCertificate", ""),
    (b"a<digitalCalibrationCertificate", ""),
    (b"<a>", ""),
])
def test_a_file_is_a_pdf_or_a_dcc_by_its_first_bytes(data, kind):
    assert examination.kind_of(data) == kind


def test_a_file_that_is_neither_says_so(roots):
    found = check(b"hello", roots)
    assert (found.kind, found.signed, found.intact, found.trusted) == ("", False, False, False)
    assert found.sha256 == hashlib.sha256(b"hello").hexdigest()
    assert found.problems == ["the file is neither a PDF nor a Digital Calibration Certificate (XML)"]


# -- a PDF --------------------------------------------------------------------------------------------------

def test_the_issued_pdf_is_genuine_with_no_problem(files, roots):
    pdf, _ = files
    found = check(pdf, roots)
    assert (found.kind, found.signed, found.intact, found.trusted) == ("pdf", True, True, True)
    assert found.genuine_signature and found.problems == []
    assert settings.LAB_NAME in found.signer and found.sha256 == hashlib.sha256(pdf).hexdigest()


def test_a_pdf_without_roots_to_trust_is_intact_not_trusted(files):
    found = check(files[0], [])
    assert found.signed and found.intact and not found.trusted and found.problems == [NOT_OURS]


def test_bytes_after_the_signature_are_not_covered(files, roots):
    found = check(files[0] + b"\n% appended\n", roots)
    assert found.signed and not found.intact and found.trusted and not found.genuine_signature
    assert found.problems == [NOT_WHOLE]


def test_a_changed_byte_under_the_signature_breaks_it(files, roots):
    pdf = bytearray(files[0])
    pdf[files[0].index(b"stream\n") + 12] ^= 0x01  # inside the first stream's data: the file still reads
    found = check(bytes(pdf), roots)
    assert found.signed and not found.intact and not found.genuine_signature
    assert "the PDF was changed after it was signed: its signature no longer matches its bytes" in found.problems
    assert NOT_WHOLE not in found.problems


def test_a_pdf_signed_twice_is_judged_by_its_last_signature(files, roots):
    """Signed again by the laboratory over the whole file: the last signature covers it all, the first not."""
    pdf, _ = files
    again = signing.outside_any_loop(sign, pdf, signing._pdf_signer(signing.credentials()))
    found = check(again, roots)
    assert found.signed and found.intact and found.trusted and found.problems == []
    # and signed again by an outsider: the last signature is theirs
    theirs = check(sign(pdf, pdf_signer(*self_made_key())), roots)
    assert theirs.intact and not theirs.trusted and theirs.signer == "Anyone (Nobody's laboratory)"
    assert theirs.problems == [NOT_OURS]


def test_a_pdf_signed_by_another_key_is_intact_and_not_ours(files, roots):
    from reports.pdf import _pdf

    found = check(sign(_pdf("<p>x</p>"), pdf_signer(*self_made_key("Lab", "Lab"))), roots)
    assert found.signed and found.intact and not found.trusted and found.problems == [NOT_OURS]
    assert found.signer == "Lab"  # the organisation is in its name: said once


def test_an_unsigned_or_unreadable_pdf_says_so(roots):
    from reports.pdf import _pdf

    found = check(_pdf("<p>x</p>"), roots)
    assert not found.signed and found.problems == ["the PDF carries no digital signature"]
    found = check(b"%PDF-1.7\nnot really", roots)
    assert not found.signed and len(found.problems) == 1 and found.problems[0].startswith("the PDF cannot be read")


def test_a_signing_time_is_read_when_a_calendar_holds_it(files, roots):
    from tests.reports.hostile_files import year_zero_pdf

    found = check(year_zero_pdf(files[0]), roots)
    assert found.signed_at is None and "the signature states a signing time no calendar holds" in found.problems
    from pyhanko.sign import fields

    from reports.pdf import _pdf

    dated = check(sign(_pdf("<p>x</p>"), pdf_signer(*self_made_key()), fields.SigSeedSubFilter.ADOBE_PKCS7_DETACHED),
                  roots)
    assert isinstance(dated.signed_at, datetime.datetime)
    assert "the signature states a signing time no calendar holds" not in dated.problems


@pytest.mark.parametrize(("byte_range", "last"), [("[ 1 2 3 4 ] /ByteRange [5 6 7 8]", [5, 6, 7, 8]),
                                                  ("[10 20 30 40]", [10, 20, 30, 40]), ("[1 2 3]", None),
                                                  ("", None)])
def test_the_last_byte_range_is_the_one_nearest_the_end(byte_range, last):
    assert examination._last_byte_range(b"%PDF /ByteRange " + byte_range.encode() + b" x" if byte_range
                                        else b"%PDF") == last


def signed_again_with_its_byte_range_written(pdf: bytes, signer, written: bytes) -> bytes:
    """``pdf`` with its ``/ByteRange [a b c d]`` and the padding pyHanko leaves after it replaced by ``written``
    (the same length: the offsets stay), signed again by ``signer`` over the same byte range, so that the
    signature covers the whole file as pyHanko reads it."""
    import asyncio
    import re

    found = re.search(rb"/ByteRange \[(\d+) (\d+) (\d+) (\d+)\] *", pdf)
    a, b, c, d = (int(n) for n in found.groups())
    assert c + d == len(pdf) and len(written) <= len(found.group(0))
    edited = pdf[:found.start()] + written.ljust(len(found.group(0))) + pdf[found.end():]
    digest = hashlib.sha256(edited[a:a + b] + edited[c:c + d]).digest()
    cms = signing.outside_any_loop(lambda: asyncio.run(signer.async_sign(digest, "sha256", use_pades=True)))
    value = cms.dump().hex().encode()
    hole = c - (a + b) - 2  # the hex digits between < and >
    assert len(value) <= hole
    return edited[:a + b] + b"<" + value + b"0" * (hole - len(value)) + b">" + edited[c:]


def byte_range_of(pdf: bytes) -> bytes:
    import re

    return re.search(rb"/ByteRange \[\d+ \d+ \d+ \d+\]", pdf).group(0)


def test_a_signature_whose_byte_range_cannot_be_read_as_written_is_not_intact(files, roots):
    """pyHanko reads the byte range and finds the whole file covered; the examination's own reading of the last
    /ByteRange written, made before pyHanko's, differs: not intact, whatever pyHanko says of its coverage."""
    pdf, signer = files[0], signing._pdf_signer(signing.credentials())
    written = byte_range_of(pdf)
    numbers = [int(n) for n in written[len(b"/ByteRange ["):-1].split()]
    cases = {
        # its name #-escaped (the same name to a PDF reader): no byte range found as written
        "hidden": b"/Byte#52ange [" + written[len(b"/ByteRange ["):],
        # a comment after it that reads as another, short of the end of the file
        "short decoy": written + b" %/ByteRange [0 1 2 3]\n",
        # a comment after it that reads as another that does end at the end of the file, but is not the signature's
        "decoy to the end": written + b" %%/ByteRange [0 1 2 %d]\n" % (numbers[2] + numbers[3] - 2),
    }
    for case, replaced in cases.items():
        found = check(signed_again_with_its_byte_range_written(pdf, signer, replaced), roots)
        assert found.signed and found.trusted and not found.intact and not found.genuine_signature, case
        assert found.problems == [NOT_WHOLE], case
    assert check(signed_again_with_its_byte_range_written(pdf, signer, written), roots).genuine_signature


def test_a_pdf_with_a_defect_readers_tolerate_is_still_examined(roots):
    """A key given twice in the cross-reference dictionary (a strict reader refuses the file; PDF readers, and
    the examination, read it): the outsider's signature over it is judged, intact and not ours, not "the PDF
    cannot be read"."""
    from pyhanko.pdf_utils.incremental_writer import IncrementalPdfFileWriter
    from pyhanko.sign import fields, signers

    from reports.pdf import _pdf

    pdf = _pdf("<p>x</p>")
    info = pdf[pdf.rindex(b"/Type /XRef"):].index(b"/Info ") + pdf.rindex(b"/Type /XRef")
    end = pdf.index(b" R", info) + 2
    root = pdf[pdf.rindex(b"/Root ", 0, info):].split(b" R", 1)[0] + b" R"
    twice = pdf[:info] + root.ljust(end - info) + pdf[end:]  # /Info replaced by /Root again: the same length
    assert len(twice) == len(pdf) and twice.count(root) == pdf.count(root) + 1
    out = io.BytesIO()
    signing.outside_any_loop(signers.sign_pdf, IncrementalPdfFileWriter(io.BytesIO(twice), strict=False),
                             signers.PdfSignatureMetadata(field_name="Signature", md_algorithm="sha256",
                                                          subfilter=fields.SigSeedSubFilter.PADES),
                             signer=pdf_signer(*self_made_key()), output=out)
    found = check(out.getvalue(), roots)
    assert found.signed and found.intact and not found.trusted and found.problems == [NOT_OURS]


# -- a DCC --------------------------------------------------------------------------------------------------

def test_the_issued_dcc_is_genuine_and_names_its_revision(files, roots):
    _, dcc = files
    found = check(dcc, roots)
    assert (found.kind, found.signed, found.intact, found.trusted) == ("dcc", True, True, True)
    assert (found.number, found.revision, found.problems) == (NUMBER, 3, [])
    assert settings.LAB_NAME in found.signer


def test_a_dcc_without_roots_is_intact_not_trusted(files):
    found = check(files[1], [])
    assert found.signed and found.intact and not found.trusted and found.problems == [NOT_OURS]
    assert (found.number, found.revision) == (NUMBER, 3)


def test_a_dcc_changed_after_signing_is_broken_and_names_what_it_says(files, roots):
    changed = files[1].replace(b">153.28<", b">153.29<")
    found = check(changed, roots)
    assert found.signed and not found.intact and not found.trusted
    assert len(found.problems) == 1 and found.problems[0].startswith("the DCC was changed after it was signed")
    assert (found.number, found.revision) == (NUMBER, 3)


def test_a_dcc_without_a_signature_is_not_signed(roots):
    found = check(unsigned_dcc(), roots)
    assert not found.signed and not found.intact
    assert found.problems == ["the DCC carries no XML signature with its signer's certificate"]
    assert (found.number, found.revision) == (NUMBER, 3)


def test_a_dcc_whose_certificate_cannot_be_read_says_so(files, roots):
    root = tree(files[1])
    root.find(f"{DS}Signature/{DS}KeyInfo/{DS}X509Data/{DS}X509Certificate").text = "AAAA"
    found = check(xml(root), roots)
    assert found.signed and not found.intact and len(found.problems) == 1
    assert found.problems[0].startswith("the signer's certificate in the DCC cannot be read")


def test_xml_that_cannot_be_read_says_so(roots):
    found = check(b"<digitalCalibrationCertificate><a></digitalCalibrationCertificate>", roots)
    assert found.kind == "dcc" and not found.signed and len(found.problems) == 1
    assert found.problems[0].startswith("the XML cannot be read")


def unsigned_part(found: Examination) -> str:
    assert found.signed and not found.intact and not found.trusted and len(found.problems) == 1
    prefix = "the DCC holds what its signature does not cover: "
    assert found.problems[0].startswith(prefix)
    assert (found.number, found.revision) == (NUMBER, 3)
    return found.problems[0].removeprefix(prefix)


def test_what_a_dcc_holds_outside_its_signature_is_named(files, roots):
    _, dcc = files
    text = dcc.decode()
    body = text[text.index("<dcc:digitalCalibrationCertificate"):]
    cases = {
        "a document type declaration": '<?xml version="1.0"?>\n<!DOCTYPE x>\n' + body,
        "an XML comment": text.replace(">153.28<", "><!-- -->153.28<"),
        "a processing instruction": text.replace(">153.28<", "><?pi x?>153.28<"),
    }
    for reason, changed in cases.items():
        assert unsigned_part(check(changed.encode(), roots)) == reason, reason
    before = '<?xml version="1.0"?>\n<!-- before -->' + body
    assert unsigned_part(check(before.encode(), roots)) == "an XML comment"
    after = text + "<!-- after -->"
    assert unsigned_part(check(after.encode(), roots)) == "an XML comment"
    pi_after = text + "<?pi after?>"
    assert unsigned_part(check(pi_after.encode(), roots)) == "a processing instruction"
    both = text.replace(">153.28<", "><!-- --><?pi x?>153.28<")
    assert unsigned_part(check(both.encode(), roots)) == "an XML comment, a processing instruction"


def test_a_dcc_entity_is_never_expanded_not_even_from_a_local_file(files, roots, tmp_path):
    """An entity declared in the DCC's own DTD, naming a file of the server (XXE): left unexpanded, so that no
    byte of that file reaches the verdict; the DTD and the reference are named."""
    _, dcc = files
    secret = tmp_path / "secret.txt"
    secret.write_text("the server's secret")
    text = dcc.decode()
    body = text[text.index("<dcc:digitalCalibrationCertificate"):]
    planted = (f'<?xml version="1.0"?>\n<!DOCTYPE x [<!ENTITY s SYSTEM "{secret.as_uri()}">]>\n'
               + body.replace(">153.28<", ">&s;<"))
    found = check(planted.encode(), roots)
    assert unsigned_part(found) == "a document type declaration, an entity reference"
    assert "secret" not in repr(found.to_dict())


def test_a_dcc_signature_out_of_place_or_with_more_inside_is_refused(files, roots):
    _, dcc = files
    root = tree(dcc)
    signature = root.find(f"{DS}Signature")
    root.insert(0, copy.deepcopy(signature))
    assert unsigned_part(check(xml(root), roots)) == "2 signatures"
    root = tree(dcc)
    signature = root.find(f"{DS}Signature")
    root.remove(signature)
    root.insert(0, signature)  # the only signature, first rather than last
    assert unsigned_part(check(xml(root), roots)) == "a signature elsewhere than the last element of the certificate"
    root = tree(dcc)
    holder = root.find("{https://ptb.de/dcc}administrativeData")
    holder.append(root.find(f"{DS}Signature"))  # the last element of a child, not of the root
    found = check(xml(root), roots)
    assert found.problems == ["the DCC carries no XML signature with its signer's certificate"]
    root = tree(dcc)
    etree.SubElement(root.find(f"{DS}Signature"), f"{DS}Object").text = "x"
    etree.SubElement(root.find(f"{DS}Signature"), "plain")
    assert unsigned_part(check(xml(root), roots)) == "content inside the signature element (plain, ds:Object)"
    root = tree(dcc)
    root.find(f"{DS}Signature").text = "planted"
    assert unsigned_part(check(xml(root), roots)) == "text inside the signature element"
    root = tree(dcc)
    root.find(f"{DS}Signature")[0].tail = "planted"
    assert unsigned_part(check(xml(root), roots)) == "text inside the signature element"
    root = tree(dcc)
    root.find(f"{DS}Signature").append(etree.Comment("x"))
    assert unsigned_part(check(xml(root), roots)) == "an XML comment, content inside the signature element (text)"


def test_a_dcc_signature_over_less_than_the_whole_document_is_refused(files, roots):
    _, dcc = files
    root = tree(dcc)
    root.find(f"{DS}Signature/{DS}SignedInfo/{DS}Reference").set("URI", "#part")
    assert unsigned_part(check(xml(root), roots)) == "a signature that does not sign the whole document"
    root = tree(dcc)
    info = root.find(f"{DS}Signature/{DS}SignedInfo")
    info.append(copy.deepcopy(info.find(f"{DS}Reference")))
    assert unsigned_part(check(xml(root), roots)) == "a signature that does not sign the whole document"


def test_a_dcc_signed_by_another_key_is_intact_and_not_ours(files, roots):
    from cryptography.hazmat.primitives.serialization import Encoding
    from signxml import XMLSigner, methods

    key, certificate = self_made_key("Someone", "Elsewhere")
    signed = XMLSigner(method=methods.enveloped, signature_algorithm="ecdsa-sha256",
                       c14n_algorithm="http://www.w3.org/2001/10/xml-exc-c14n#").sign(
        tree(unsigned_dcc()), key=key, cert=[certificate.public_bytes(Encoding.PEM).decode()])
    found = check(xml(signed), roots)
    assert found.signed and found.intact and not found.trusted and found.problems == [NOT_OURS]
    assert found.signer == "Someone (Elsewhere)" and (found.number, found.revision) == (NUMBER, 3)


@pytest.mark.parametrize(("identifier", "named"), [(f"{NUMBER}-rev12", (NUMBER, 12)), (f"{NUMBER}-rev", ("", None)),
                                                    (f"{NUMBER}-revX", ("", None)), ("-rev3", ("", None)),
                                                    (f" {NUMBER}-rev0 ", (NUMBER, 0)), ("", ("", None))])
def test_a_dcc_names_the_number_and_revision_of_its_identifier(identifier, named):
    found = Examination()
    examination._named(tree(unsigned_dcc(identifier)), found)
    assert (found.number, found.revision) == named
    examination._named(None, found)
    assert (found.number, found.revision) == named


def identified_dcc(identifier: str, *identifications: tuple[str | None, str]) -> bytes:
    """A DCC of #33's form: its number and revision among its coreData identifications, by refType."""
    rows = "".join(f'<dcc:identification{f" refType={ref!r}" if ref else ""}><dcc:issuer>calibrationLaboratory'
                   f'</dcc:issuer><dcc:value>{value}</dcc:value></dcc:identification>'
                   for ref, value in identifications)
    return unsigned_dcc(identifier).replace(b"</dcc:uniqueIdentifier>",
                                            f"</dcc:uniqueIdentifier><dcc:identifications>{rows}"
                                            "</dcc:identifications>".encode())


@pytest.mark.parametrize(("identifications", "named"), [
    ((("camcal_certificateNumber", NUMBER), ("camcal_certificateRevision", "4")), (NUMBER, 4)),
    ((("camcal_certificateRevision", "4"), ("camcal_certificateNumber", NUMBER)), (NUMBER, 4)),
    ((("camcal_certificateNumber", NUMBER),), ("", None)),  # a number without its revision names none
    ((("camcal_certificateNumber", NUMBER), ("camcal_certificateRevision", "x")), ("", None)),
    (((None, NUMBER), (None, "4")), (NUMBER, 3)),  # no refTypes: the identifier of a DCC issued before (rev3)
])
def test_a_dcc_with_a_uuid_names_the_number_and_revision_of_its_identifications(identifications, named):
    found = Examination()
    examination._named(tree(identified_dcc("urn:uuid:5b1c1a56-0d1e-4a4b-9a38-1f1b0f1c2d3e", *identifications)
                            if identifications[0][0] else identified_dcc(f"{NUMBER}-rev3", *identifications)), found)
    assert (found.number, found.revision) == named


@pytest.mark.parametrize(("common_name", "organization", "said"), [("A", "B", "A (B)"), ("A of B", "B", "A of B"),
                                                                   ("", "B", "B"), ("A", "", "A")])
def test_a_signer_is_said_as_a_person_reads_it(common_name, organization, said):
    assert examination._signer_name(common_name, organization) == said


# -- the parent's call of the child -------------------------------------------------------------------------

def test_the_check_in_the_child_is_the_check(files):
    pdf, dcc = files
    found = signing.examine(dcc)
    assert (found.kind, found.signed, found.intact, found.trusted, found.number, found.revision, found.unchecked,
            found.problems) == ("dcc", True, True, True, NUMBER, 3, "", [])


def test_unreadable_trust_roots_and_a_check_past_its_limits_are_said_first(files, settings, tmp_path):
    _, dcc = files
    settings.SIGNING_TRUST_FILE = str(tmp_path / "missing.pem")
    found = signing.examine(dcc)
    assert found.intact and not found.trusted and found.problems[1:] == [NOT_OURS]
    assert found.problems[0].startswith("the laboratory's trust roots cannot be read: ")
    settings.SIGNING_TRUST_FILE = ""
    settings.FILE_CHECK_MEMORY_MB = 1
    found = signing.examine(dcc)
    assert found.unchecked and not found.genuine_signature and found.kind == "dcc"
    assert found.sha256 == hashlib.sha256(dcc).hexdigest()
    assert found.problems == [f"the file could not be checked: {found.unchecked}"]
    assert "more than 1 MB of memory" in found.unchecked
