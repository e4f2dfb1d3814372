"""The laboratory's digital signatures, and the check of a file against them.

Every issued revision is sealed at issue (``seal``): its DCC gets an enveloped XML signature (signxml)
that carries the signer's certificate and chain; the DCC is attached inside the PDF as an associated file
(relationship /Alternative: the same certificate for machines); the PDF is then signed PAdES (pyHanko) in
one incremental update that covers the entire file, with the signer's certificate and chain embedded and
the signing time in the signed attributes. An amendment is a new PDF with its own signature: the earlier
revision's bytes, and so its signature, are untouched.

The key, its certificates and the trust roots come from calibration/signing_keys.py. ``examine`` checks a
PDF or a DCC offline, against those roots.
"""

import asyncio
import concurrent.futures
import datetime
import functools
import hashlib
import io
import tempfile
import warnings
from dataclasses import dataclass, field

from django.conf import settings

from calibration.signing_keys import Credentials, SigningError, credentials, trust_roots

# pyHanko imports cryptography's DSA, which this laboratory never uses: its deprecation is not our message
warnings.filterwarnings("ignore", message="DSA is deprecated", module="pyhanko")

DCC_FILE_NAME = "dcc.xml"
# Room for the CMS signature in the PDF (bytes of DER): the chain plus the signature and its attributes.
# Given, pyHanko signs once; left to estimate, it signs twice.
SIGNATURE_SLACK_BYTES = 4096


def _der(certificate) -> bytes:
    from cryptography.hazmat.primitives.serialization import Encoding

    return certificate.public_bytes(Encoding.DER)


def _pem(certificate) -> str:
    from cryptography.hazmat.primitives.serialization import Encoding

    return certificate.public_bytes(Encoding.PEM).decode()


@functools.lru_cache(maxsize=8)
def _pdf_signer(found: Credentials):
    from asn1crypto import keys, x509
    from cryptography.hazmat.primitives import serialization
    from pyhanko.sign import signers
    from pyhanko_certvalidator.registry import SimpleCertificateStore

    key = keys.PrivateKeyInfo.load(found.key.private_bytes(serialization.Encoding.DER,
                                                           serialization.PrivateFormat.PKCS8,
                                                           serialization.NoEncryption()))
    return signers.SimpleSigner(signing_cert=x509.Certificate.load(_der(found.certificate)), signing_key=key,
                                cert_registry=SimpleCertificateStore.from_certs(
                                    [x509.Certificate.load(_der(c)) for c in found.chain]))


def outside_any_loop(function, *args, **kwargs):
    """``function(*args, **kwargs)``, in a thread of its own when this one runs an event loop.

    pyHanko's signing and validation are asynchronous inside and start their own loop (``asyncio.run``),
    which a thread that already runs one refuses: under an ASGI server, or Playwright's sync API in the
    browser tests."""
    try:
        asyncio.get_running_loop()
    except RuntimeError:
        return function(*args, **kwargs)
    with concurrent.futures.ThreadPoolExecutor(max_workers=1) as pool:
        return pool.submit(function, *args, **kwargs).result()


def sign_dcc(document: bytes, found: Credentials) -> bytes:
    """The DCC with an enveloped XML signature (the last child of its root, where DCC 3.2.0 puts it)."""
    from cryptography.hazmat.primitives.asymmetric import ec
    from lxml import etree
    from signxml import XMLSigner, methods

    algorithm = "ecdsa-sha256" if isinstance(found.key, ec.EllipticCurvePrivateKey) else "rsa-sha256"
    root = etree.fromstring(document, parser=etree.XMLParser(resolve_entities=False, no_network=True))
    signed = XMLSigner(method=methods.enveloped, signature_algorithm=algorithm, digest_algorithm="sha256").sign(
        root, key=found.key, cert=[_pem(found.certificate), *map(_pem, found.chain)])
    return etree.tostring(signed, xml_declaration=True, encoding="utf-8")


def seal(pdf: bytes, dcc: bytes, *, number: str, revision: int, issued_at: datetime.datetime) -> tuple[bytes, bytes]:
    """The issued PDF with its DCC attached, both signed when a key is installed: (pdf, dcc)."""
    from pyhanko.pdf_utils import embed, generic
    from pyhanko.pdf_utils.incremental_writer import IncrementalPdfFileWriter
    from pyhanko.sign import fields, signers

    found = credentials()
    if found is not None:
        dcc = sign_dcc(dcc, found)
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf))
    data = embed.EmbeddedFileObject.from_file_data(
        writer, data=dcc, mime_type="application/xml",
        params=embed.EmbeddedFileParams(creation_date=issued_at, modification_date=issued_at))
    embed.embed_file(writer, embed.FileSpec(
        file_spec_string=DCC_FILE_NAME, file_name=DCC_FILE_NAME, embedded_data=data,
        description=f"Digital Calibration Certificate (PTB DCC 3.2.0) of {number} revision {revision}",
        af_relationship=generic.pdf_name("/Alternative")))
    out = io.BytesIO()
    if found is None:
        writer.write(out)
        return out.getvalue(), dcc
    metadata = signers.PdfSignatureMetadata(
        field_name="LaboratorySignature", md_algorithm="sha256", subfilter=fields.SigSeedSubFilter.PADES,
        name=settings.LAB_NAME, reason=f"Certificate {number} revision {revision}, issued by {settings.LAB_NAME}",
        location=settings.LAB_ADDRESS.splitlines()[0] if settings.LAB_ADDRESS else None)
    # in the file's hexadecimal digits: two per byte of DER
    reserved = 2 * (SIGNATURE_SLACK_BYTES + sum(len(_der(c)) for c in (found.certificate, *found.chain)))
    outside_any_loop(signers.sign_pdf, writer, metadata, signer=_pdf_signer(found), output=out,
                     bytes_reserved=reserved)
    return out.getvalue(), dcc


# -- checking a file --------------------------------------------------------------------------------------

@dataclass
class Examination:
    """What a file says of itself: its kind, its signature, and the revision it names."""

    kind: str = ""  # "pdf", "dcc" or "" (neither)
    sha256: str = ""
    signed: bool = False
    intact: bool = False  # the signed bytes are unchanged (and, for a PDF, the signature covers the whole file)
    trusted: bool = False  # the signer's certificate chains to a trust root of the laboratory
    signer: str = ""
    signed_at: datetime.datetime | None = None
    number: str = ""  # the certificate the DCC names (a PDF is matched by its bytes)
    revision: int | None = None
    problems: list[str] = field(default_factory=list)

    @property
    def genuine_signature(self) -> bool:
        return self.signed and self.intact and self.trusted


@functools.lru_cache(maxsize=8)
def _trust_file(pems: tuple[str, ...]) -> str:
    """A PEM file of the trust roots, for signxml (which reads a path); one per set of roots per process."""
    handle = tempfile.NamedTemporaryFile("w", prefix="lab-trust-", suffix=".pem", delete=False)
    with handle:
        handle.write("".join(pems))
    return handle.name


def examine(data: bytes) -> Examination:
    """Check a PDF or DCC file offline: never raises on what a visitor uploads."""
    found = Examination(sha256=hashlib.sha256(data).hexdigest())
    try:
        roots = trust_roots()
    except SigningError as error:
        roots = []
        found.problems.append(f"the laboratory's trust roots cannot be read: {error}")
    head = data[:1024].lstrip()
    if head.startswith(b"%PDF"):
        found.kind = "pdf"
        _examine_pdf(data, roots, found)
    elif head.startswith(b"<") and b"digitalCalibrationCertificate" in data[:4096]:
        found.kind = "dcc"
        _examine_dcc(data, roots, found)
    else:
        found.problems.append("the file is neither a PDF nor a Digital Calibration Certificate (XML)")
    return found


def _examine_pdf(data: bytes, roots: list, found: Examination) -> None:
    from asn1crypto import x509
    from pyhanko.pdf_utils.misc import PdfError
    from pyhanko.pdf_utils.reader import PdfFileReader
    from pyhanko.sign.validation import validate_pdf_signature
    from pyhanko.sign.validation.status import SignatureCoverageLevel
    from pyhanko_certvalidator import ValidationContext

    try:
        signatures = PdfFileReader(io.BytesIO(data), strict=False).embedded_signatures
    except (PdfError, ValueError, KeyError, TypeError, IndexError, AttributeError) as error:
        found.problems.append(f"the PDF cannot be read ({error})")
        return
    if not signatures:
        found.problems.append("the PDF carries no digital signature")
        return
    found.signed = True
    context = ValidationContext(trust_roots=[x509.Certificate.load(_der(c)) for c in roots], allow_fetching=False)
    try:
        status = outside_any_loop(validate_pdf_signature, signatures[-1], context)
    except Exception as error:  # noqa: BLE001 - a visitor's file: any failure of the validator is a verdict
        found.problems.append(f"the signature cannot be checked ({type(error).__name__}: {error})")
        return
    entire = status.coverage == SignatureCoverageLevel.ENTIRE_FILE
    found.intact = bool(status.intact and status.valid and entire)
    found.trusted = bool(status.trusted)
    if status.signing_cert:
        names = status.signing_cert.subject.native
        found.signer = _signer_name(names.get("common_name", ""), names.get("organization_name", ""))
    found.signed_at = status.signer_reported_dt
    if not (status.intact and status.valid):
        found.problems.append("the PDF was changed after it was signed: its signature no longer matches its bytes")
    elif not entire:
        found.problems.append("the signature does not cover the whole file: something was added after signing")
    if not status.trusted:
        found.problems.append("the signer's certificate does not chain to the laboratory's root")


def _examine_dcc(data: bytes, roots: list, found: Examination) -> None:
    import base64

    from cryptography import x509
    from cryptography.x509.oid import NameOID
    from lxml import etree
    from signxml import InvalidInput, InvalidSignature

    try:
        root = etree.fromstring(data, parser=etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False))
    except etree.XMLSyntaxError as error:
        found.problems.append(f"the XML cannot be read ({error})")
        return
    ds = "{http://www.w3.org/2000/09/xmldsig#}"
    certificates = root.findall(f"{ds}Signature/{ds}KeyInfo/{ds}X509Data/{ds}X509Certificate")
    if root.find(f"{ds}Signature") is None or not certificates:
        found.problems.append("the DCC carries no XML signature with its signer's certificate")
        _named(root, found)
        return
    found.signed = True
    try:
        leaf = x509.load_der_x509_certificate(base64.b64decode("".join(certificates[0].text.split())))
    except ValueError as error:
        found.problems.append(f"the signer's certificate in the DCC cannot be read ({error})")
        return
    found.signer = _signer_name(*(", ".join(a.value for a in leaf.subject.get_attributes_for_oid(oid))
                                  for oid in (NameOID.COMMON_NAME, NameOID.ORGANIZATION_NAME)))
    try:
        verified, found.trusted = _verified_dcc(data, roots, leaf)
    except (InvalidSignature, InvalidInput) as error:
        found.problems.append(f"the DCC was changed after it was signed ({error})")
        _named(root, found)
        return
    if not found.trusted:
        found.problems.append("the signer's certificate does not chain to the laboratory's root")
    found.intact = True
    _named(verified.signed_xml, found)  # what was signed names the revision, not what surrounds it


def _verified_dcc(data: bytes, roots: list, leaf):
    """signxml's verification and whether it is trusted: by the laboratory's roots, else by the certificate the
    DCC carries (intact, not trusted). Raises signxml's InvalidSignature when the signed bytes changed."""
    from signxml import InvalidCertificate, XMLVerifier

    if roots:
        try:
            return XMLVerifier().verify(data, ca_pem_file=_trust_file(tuple(_pem(c) for c in roots))), True
        except InvalidCertificate:  # a subclass of InvalidSignature: the chain, not the bytes
            pass
    return XMLVerifier().verify(data, x509_cert=leaf), False


def _signer_name(common_name: str, organization: str) -> str:
    """A signer as a person reads it: its common name, and its organisation where the name does not say it."""
    if organization and organization not in common_name:
        return f"{common_name} ({organization})" if common_name else organization
    return common_name


def _named(root, found: Examination) -> None:
    """The number and revision a DCC's unique identifier gives ("CAL-2026-0001-rev0")."""
    if root is None:
        return
    identifier = root.find("{https://ptb.de/dcc}administrativeData/{https://ptb.de/dcc}coreData/"
                           "{https://ptb.de/dcc}uniqueIdentifier")
    text = (identifier.text or "").strip() if identifier is not None else ""
    number, _, revision = text.rpartition("-rev")
    if number and revision.isdigit():
        found.number, found.revision = number, int(revision)
