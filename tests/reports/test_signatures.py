"""Signed certificates that anyone can check offline (issue #21, parts 2 and 3).

The checks are tools we did not write: pyHanko's validator for the PAdES signature of the PDF (intact, the
entire file covered, trusted with the laboratory's root), signxml's verifier for the DCC's XML signature,
xmlschema for the DCC's schema. One changed byte, or one changed value, breaks each. The test run signs
with a demo CA of its own (config/settings/test.py).
"""

import io
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import xmlschema
from cryptography import x509
from django.conf import settings
from django.urls import reverse
from lxml import etree
from pyhanko.keys import load_cert_from_pemder
from pyhanko.pdf_utils.reader import PdfFileReader
from pyhanko.sign.validation import validate_pdf_signature
from pyhanko.sign.validation.status import SignatureCoverageLevel
from pyhanko_certvalidator import ValidationContext
from rest_framework.test import APIClient
from signxml import InvalidDigest, InvalidSignature

from reports import dcc, signing
from reports.demo_keys import make_demo_signer
from tests import factories
from tests.reports.test_dcc import cfl_of

# One issued certificate for the module: its tests check it and altered copies (an amendment inside their own
# savepoint); those that need a calibration of their own are tests/reports/test_signing_apart.py.
pytestmark = pytest.mark.usefixtures("certificate_world")


def pyhanko_status(pdf: bytes, trust_file: str = ""):
    """pyHanko's verdict on the laboratory's signature, with its difference analysis of what follows it."""
    reader = PdfFileReader(io.BytesIO(pdf))
    assert len(reader.embedded_regular_signatures) == 1
    roots = [load_cert_from_pemder(trust_file or settings.SIGNING_CHAIN_FILE)]
    # pyHanko's own loop, beside Playwright's if a browser test of this worker left one running
    return signing.outside_any_loop(validate_pdf_signature, reader.embedded_regular_signatures[0],
                                    ValidationContext(trust_roots=roots))


def covered_to_the_end(pdf: bytes, status) -> bool:
    """PAdES-B-LTA's coverage: the signature over its whole revision, only validation data and a document
    timestamp after it (pyHanko's difference analysis), and that timestamp over the entire file."""
    from pyhanko.sign.validation.status import ModificationLevel

    archive = PdfFileReader(io.BytesIO(pdf)).embedded_timestamp_signatures[-1]
    archive.compute_integrity_info()
    return (status.coverage == SignatureCoverageLevel.ENTIRE_REVISION
            and status.modification_level == ModificationLevel.LTA_UPDATES
            and archive.evaluate_signature_coverage() == SignatureCoverageLevel.ENTIRE_FILE)


def xades_verified(document: bytes):
    """signxml's XAdES verification of a DCC against the laboratory's root: the result for the document (the
    others are its signed properties and key info)."""
    from signxml.xades import XAdESVerifier

    results = XAdESVerifier().verify(document, ca_pem_file=settings.SIGNING_CHAIN_FILE)
    [whole] = [r for r in results if r.signed_xml is not None and r.signed_xml.tag.endswith("CalibrationCertificate")]
    return whole


def attached_files(pdf: bytes) -> dict:
    """The PDF's embedded files by name, and the catalogue's associated files (/AF)."""
    reader = PdfFileReader(io.BytesIO(pdf))
    names = reader.root["/Names"]["/EmbeddedFiles"]["/Names"]
    files = {str(names[i]): names[i + 1].get_object() for i in range(0, len(names), 2)}
    associated = [spec.get_object()["/UF"] for spec in reader.root["/AF"]]
    return {name: spec["/EF"]["/F"].get_object().data for name, spec in files.items()}, files, associated


def flipped(data: bytes, at: int) -> bytes:
    changed = bytearray(data)
    changed[at] ^= 0x01
    return bytes(changed)


def test_the_issued_pdf_is_signed_pades_over_the_entire_file_by_the_laboratory(issued, tmp_path):
    pdf = issued.pdf
    status = pyhanko_status(pdf)
    assert status.intact and status.valid and status.trusted, status.pretty_print_details()
    assert covered_to_the_end(pdf, status)
    assert settings.LAB_NAME in status.signing_cert.subject.human_friendly
    assert abs((status.signer_reported_dt - issued.issued_at).total_seconds()) < 60
    # the chain travels with the signature: the root is found from the embedded certificates alone
    assert len(status.validation_path) == 2
    # one changed byte inside what the signature covers (the page content, before the signature) breaks it
    broken = pyhanko_status(flipped(pdf, len(pdf) // 3))
    assert not broken.intact
    # a root we did not install does not trust it
    other = make_demo_signer(tmp_path, "Another laboratory")["chain"]
    assert not pyhanko_status(pdf, str(other)).trusted


def test_the_dcc_is_signed_carries_its_certificate_and_is_attached_inside_the_pdf(issued):
    document = issued.dcc
    xmlschema_ok = dcc._schema().is_valid(document.decode())
    assert xmlschema_ok  # the signed DCC still validates against DCC 3.3.0 (ds:Signature where it allows)
    verified = xades_verified(document)
    value, _, _ = cfl_of(etree.tostring(verified.signed_xml))
    assert value == round(issued.certified.result["cfl_mm"]["value"], 3)  # as the PDF states it
    data, files, associated = attached_files(issued.pdf)
    assert data == {signing.DCC_FILE_NAME: document}
    assert str(files[signing.DCC_FILE_NAME]["/AFRelationship"]) == "/Alternative"
    assert [str(name) for name in associated] == [signing.DCC_FILE_NAME]


def test_a_changed_value_or_byte_of_the_dcc_breaks_its_signature(issued):
    document = issued.dcc
    value = f"{issued.certified.result['cfl_mm']['value']:.6g}".encode()
    assert value in document
    changed = document.replace(value, value[:-1] + (b"1" if value[-1:] != b"1" else b"2"), 1)
    with pytest.raises(InvalidDigest):
        xades_verified(changed)
    at = document.index(b"SignatureValue>") + len(b"SignatureValue>") + 4  # one base64 digit of the signature
    other = b"B" if document[at:at + 1] == b"A" else b"A"
    with pytest.raises(InvalidSignature):
        xades_verified(document[:at] + other + document[at + 1:])
    # the schema still passes the changed value: only the signature tells
    assert dcc._schema().is_valid(changed.decode())
    with pytest.raises(xmlschema.XMLSchemaValidationError):
        dcc._schema().validate(changed.replace(b"<dcc:performanceLocation>laboratory",
                                               b"<dcc:performanceLocation>").decode())


def test_the_api_answers_the_dcc_as_issued_signed(issued, people):
    api = APIClient()
    api.force_authenticate(people["reviewer"])
    response = api.get(reverse("api-certificate-dcc", args=[issued.number]))
    assert response.status_code == 200 and response.content == issued.dcc
    xades_verified(response.content)


def test_an_amendment_signs_its_own_pdf_and_leaves_the_earlier_signature_valid(issued, people):
    from reports import services

    before = issued.pdf
    amendment = services.certificate_amend(certificate=issued, user=people["signatory"], password=factories.PASSWORD,
                                           reason="The customer's address was misspelt.")
    issued.refresh_from_db()
    assert issued.pdf == before and pyhanko_status(before).intact and pyhanko_status(before).trusted
    status = pyhanko_status(amendment.pdf)
    assert status.intact and status.trusted and covered_to_the_end(amendment.pdf, status)
    verified = xades_verified(amendment.dcc).signed_xml
    # its own UUID (#33, 5), and the one it replaces as the amended revision's DCC states it
    core = "{https://ptb.de/dcc}administrativeData/{https://ptb.de/dcc}coreData/{https://ptb.de/dcc}"
    assert verified.find(f"{core}uniqueIdentifier").text == amendment.dcc_uuid.urn != issued.dcc_uuid.urn
    assert verified.find(f"{core}reportAmendedSubstituted/{{https://ptb.de/dcc}}typeOfChange").text == "amended"
    assert verified.find(f"{core}reportAmendedSubstituted/{{https://ptb.de/dcc}}replacedUniqueIdentifier"
                         ).text == issued.dcc_uuid.urn
    assert (signing.examine(amendment.dcc).number, signing.examine(amendment.dcc).revision) == (issued.number, 1)


def test_examine_says_what_a_file_is(issued):
    pdf, document = issued.pdf, issued.dcc
    good = signing.examine(pdf)
    assert (good.kind, good.signed, good.intact, good.trusted) == ("pdf", True, True, True)
    assert settings.LAB_NAME in good.signer
    bad = signing.examine(flipped(pdf, len(pdf) // 3))
    assert bad.signed and not bad.intact and bad.problems
    xml = signing.examine(document)
    assert (xml.kind, xml.intact, xml.trusted, xml.number, xml.revision) == ("dcc", True, True, issued.number, 0)
    from reports.selectors import examination_verdict

    assert examination_verdict(good, issued.number).genuine
    elsewhere = examination_verdict(good, "CAL-1999-0001")  # checked on another number's page
    assert not elsewhere.genuine
    assert elsewhere.summary == f"the file is a revision of {issued.number}, not of CAL-1999-0001"
    for junk in (b"", b"hello", b"%PDF-1.7\nnot really", b"<digitalCalibrationCertificate/>", b"<a>" * 1000):
        found = signing.examine(junk)
        assert not found.genuine_signature and found.problems, junk[:20]


def test_the_verify_page_checks_an_uploaded_pdf_or_dcc(client, issued):
    from django.core.files.uploadedfile import SimpleUploadedFile

    url = reverse("reports:verify", args=[issued.number])
    for name, data, expected in (("c.pdf", issued.pdf, "Genuine"), ("c.dcc.xml", issued.dcc, "Genuine")):
        page = client.post(url, {"pdf": SimpleUploadedFile(name, data)}).content.decode()
        assert expected in page and "Signature: intact, trusted" in page, name
        assert f"revision 0 of {issued.number}" in page
    page = client.post(url, {"pdf": SimpleUploadedFile("c.pdf", flipped(issued.pdf, len(issued.pdf) // 3))})
    assert page.status_code == 200
    text = page.content.decode()
    assert "Not genuine" in text and "changed after it was signed" in text
    # the page without a number: the file says which certificate it is
    page = client.post(reverse("reports:verify-number"), {"pdf": SimpleUploadedFile("c.xml", issued.dcc)})
    assert page.status_code == 200 and f"revision 0 of {issued.number}" in page.content.decode()
    page = client.post(reverse("reports:verify-number"), {"pdf": SimpleUploadedFile("x.txt", b"nothing")})
    assert page.status_code == 200 and "neither a PDF nor a Digital Calibration Certificate" in page.content.decode()


def test_the_demo_signer_command_makes_a_key_that_signs(tmp_path, settings):
    result = subprocess.run([sys.executable, "manage.py", "demo_signer", str(tmp_path / "signing")],
                            capture_output=True, text=True, check=True, cwd=settings.BASE_DIR,
                            env={**os.environ, "LAB_DEMO": "1"})
    values = dict(line.split("=", 1) for line in result.stdout.splitlines() if line.startswith("SIGNING_"))
    assert set(values) == {"SIGNING_KEY_FILE", "SIGNING_CERT_FILE", "SIGNING_CHAIN_FILE", "SIGNING_CRL_FILE"}
    settings.SIGNING_KEY_FILE, settings.SIGNING_CERT_FILE = values["SIGNING_KEY_FILE"], values["SIGNING_CERT_FILE"]
    settings.SIGNING_CHAIN_FILE = values["SIGNING_CHAIN_FILE"]
    found = signing.credentials()
    assert "DEMO" in found.subject and settings.LAB_NAME in found.subject
    first = x509.load_pem_x509_crl(Path(values["SIGNING_CRL_FILE"]).read_bytes())
    assert first.issuer == found.chain[0].subject and len(first) == 0  # the CA's CRL, nothing revoked
    assert first.is_signature_valid(found.chain[0].public_key())
    time.sleep(1.1)  # a CRL is dated to the second
    again = subprocess.run([sys.executable, "manage.py", "demo_signer", str(tmp_path / "signing")],
                           capture_output=True, text=True, check=True, cwd=settings.BASE_DIR,
                           env={**os.environ, "LAB_DEMO": "1"})
    assert "is kept" in again.stdout  # make run twice: the same key, and a CRL issued anew
    assert x509.load_pem_x509_certificate(Path(values["SIGNING_CERT_FILE"]).read_bytes()) == found.certificate
    renewed = x509.load_pem_x509_crl(Path(values["SIGNING_CRL_FILE"]).read_bytes())
    assert renewed.last_update_utc > first.last_update_utc and renewed.is_signature_valid(found.chain[0].public_key())
    refused = subprocess.run([sys.executable, "manage.py", "demo_signer", str(tmp_path / "real")],
                             capture_output=True, text=True, cwd=settings.BASE_DIR, env={**os.environ, "LAB_DEMO": "0"})
    assert refused.returncode != 0 and "not a demo" in refused.stderr and not (tmp_path / "real").exists()


def test_signing_and_checking_work_inside_a_running_event_loop(issued):
    """An ASGI server runs requests in an event loop; pyHanko then runs beside it, not inside it."""
    import asyncio

    from reports.pdf import _pdf

    unsigned = _pdf("<html><body><p>A page</p></body></html>")

    async def inside():
        pdf, _ = signing.seal(unsigned, issued.dcc, number="CAL-1", revision=9, issued_at=issued.issued_at)
        return signing.examine(pdf), signing.examine(issued.pdf)

    sealed, original = asyncio.run(inside())
    assert original.intact and original.trusted
    assert sealed.signed and sealed.intact and sealed.trusted


def test_a_pkcs12_key_signs_and_a_wrong_passphrase_is_named(issued, tmp_path, settings):
    from cryptography import x509
    from cryptography.hazmat.primitives import serialization
    from cryptography.hazmat.primitives.serialization import pkcs12

    from reports.signing_keys import SigningError

    paths = make_demo_signer(tmp_path, "PKCS laboratory")
    key = serialization.load_pem_private_key(paths["key"].read_bytes(), None)
    bundle = tmp_path / "signer.p12"
    bundle.write_bytes(pkcs12.serialize_key_and_certificates(
        b"signer", key, x509.load_pem_x509_certificate(paths["cert"].read_bytes()),
        x509.load_pem_x509_certificates(paths["chain"].read_bytes()),
        serialization.BestAvailableEncryption(b"a passphrase")))
    settings.SIGNING_KEY_FILE = settings.SIGNING_CERT_FILE = settings.SIGNING_CHAIN_FILE = ""
    settings.SIGNING_PKCS12_FILE, settings.SIGNING_KEY_PASSPHRASE = str(bundle), "a passphrase"
    settings.SIGNING_CRL_FILE = str(paths["crl"])
    from reports.pdf import _pdf

    pdf, document = signing.seal(_pdf("<html><body><p>A page</p></body></html>"), issued.dcc, number="CAL-1",
                                 revision=0, issued_at=issued.issued_at)
    status = pyhanko_status(pdf, str(paths["chain"]))
    assert status.intact and status.trusted and "PKCS laboratory" in status.signing_cert.subject.human_friendly
    settings.SIGNING_KEY_PASSPHRASE = "not it"
    with pytest.raises(SigningError, match=str(bundle)):
        signing.credentials()
