"""The laboratory's digital signatures, and the check of a file against them.

Every issued revision is sealed at issue (``seal``): its DCC gets an enveloped XML signature (signxml)
that carries the signer's certificate and chain; the DCC is attached inside the PDF as an associated file
(relationship /Alternative: the same certificate for machines); the PDF is then signed PAdES (pyHanko) in
one incremental update that covers the entire file, with the signer's certificate and chain embedded and
the signing time in the signed attributes. An amendment is a new PDF with its own signature: the earlier
revision's bytes, and so its signature, are untouched.

The key, its certificates and the trust roots come from reports/signing_keys.py. ``examine`` checks a
PDF or a DCC offline, against those roots, in a confined child process (reports/examination.py).
"""

import asyncio
import concurrent.futures
import datetime
import functools
import hashlib
import io
import warnings

from django.conf import settings

from common import confined
from reports import signing_keys
from reports.examination import Examination, kind_of
from reports.signing_keys import Credentials, SigningError, credentials, trust_roots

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


def _asn1(certificate):
    """A cryptography certificate as asn1crypto's, which pyHanko takes."""
    from asn1crypto import x509

    return x509.Certificate.load(_der(certificate))


def _asn1_key(key):
    """A cryptography private key as asn1crypto's PKCS#8, which pyHanko takes."""
    from asn1crypto import keys
    from cryptography.hazmat.primitives import serialization

    return keys.PrivateKeyInfo.load(key.private_bytes(serialization.Encoding.DER, serialization.PrivateFormat.PKCS8,
                                                      serialization.NoEncryption()))


@functools.lru_cache(maxsize=8)
def _pdf_signer(found: Credentials):
    from pyhanko.sign import signers
    from pyhanko_certvalidator.registry import SimpleCertificateStore

    return signers.SimpleSigner(signing_cert=_asn1(found.certificate), signing_key=_asn1_key(found.key),
                                cert_registry=SimpleCertificateStore.from_certs([_asn1(c) for c in found.chain]))


# Room for the signature's RFC 3161 timestamp token: the authority's signed answer and its certificates.
TIMESTAMP_SLACK_BYTES = 8192


MAX_TIMESTAMP_REPLY_BYTES = 65536  # an RFC 3161 reply is a token and a few certificates: a few KiB


def _http_timestamper(url: str, seconds: float):
    """pyHanko's RFC 3161 client over HTTP, with a deadline for the whole answer (``seconds``: requests'
    own timeout is per read, which a server that trickles never meets) and a bound on its size; an answer
    that is not a timestamp reply is pyHanko's TimestampRequestError, as a refused connection is."""
    import time

    import requests
    from asn1crypto import tsp
    from pyhanko.sign.timestamps import TimestampRequestError
    from pyhanko.sign.timestamps.common_utils import set_tsp_headers
    from pyhanko.sign.timestamps.requests_client import RequestsHTTPTimeStamper

    class Bounded(RequestsHTTPTimeStamper):
        async def async_request_tsa_response(self, req):
            return await asyncio.to_thread(self._answer, req)

        def _answer(self, req):
            deadline = time.monotonic() + seconds
            try:
                with requests.post(url, req.dump(), headers=set_tsp_headers({}), timeout=seconds,
                                   stream=True) as answer:
                    body = b""
                    for chunk in answer.iter_content(4096):
                        body += chunk
                        if time.monotonic() > deadline or len(body) > MAX_TIMESTAMP_REPLY_BYTES:
                            raise TimestampRequestError(f"no whole answer within {seconds:g} s and "
                                                        f"{MAX_TIMESTAMP_REPLY_BYTES} bytes")
                    kind = answer.headers.get("Content-Type", "")
                    if answer.status_code != 200 or kind != "application/timestamp-reply":
                        raise TimestampRequestError(f"HTTP {answer.status_code}, {kind or 'no content type'}")
            except (OSError, requests.RequestException) as error:
                raise TimestampRequestError(f"{type(error).__name__}: {error}") from None
            try:
                reply = tsp.TimeStampResp.load(body)
                reply["status"]["status"].native, reply["time_stamp_token"].dump()  # noqa: B018 - parsed now
            except (ValueError, TypeError, KeyError) as error:
                raise TimestampRequestError(f"not a timestamp reply ({error})") from None
            return reply

    return Bounded(url, timeout=seconds)


def _authority() -> str:
    """The timestamp authority as a message names it: its URL, or the setting of the key in the process."""
    return settings.TSA_URL.strip() or "TSA_KEY_FILE"


def timestamper():
    """pyHanko's client of the configured timestamp authority (``signing_keys.timestamps``), or None."""
    source = signing_keys.timestamps()
    if source == "url":
        return _http_timestamper(settings.TSA_URL.strip(), settings.TSA_TIMEOUT_S)
    if source == "local":
        return _local_timestamper(signing_keys.local_authority())
    return None


@functools.lru_cache(maxsize=4)
def _local_timestamper(authority: Credentials):
    from pyhanko.sign.timestamps import DummyTimeStamper

    # pyHanko's authority in the process: the time of this machine's clock, signed with the demo TSA's key
    return DummyTimeStamper(tsa_cert=_asn1(authority.certificate), tsa_key=_asn1_key(authority.key),
                            certs_to_embed=[_asn1(c) for c in authority.chain])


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


XADES = "http://uri.etsi.org/01903/v1.3.2#"
EXCLUSIVE_C14N = "http://www.w3.org/2001/10/xml-exc-c14n#"
INCLUSIVE_C14N = "http://www.w3.org/TR/2001/REC-xml-c14n-20010315"


def sign_dcc(document: bytes, found: Credentials, stamper=None) -> bytes:
    """The DCC with an enveloped XML signature (the last child of its root, where DCC 3.2.0 and 3.3.0 put it),
    XAdES baseline B-B: its signing time and the signer's certificate digest in signed properties; with a
    timestamp authority (``stamper``, pyHanko's), B-T: an RFC 3161 timestamp over its signature value."""
    from cryptography.hazmat.primitives.asymmetric import ec
    from lxml import etree
    from signxml import methods
    from signxml.xades import XAdESSigner

    algorithm = "ecdsa-sha256" if isinstance(found.key, ec.EllipticCurvePrivateKey) else "rsa-sha256"
    root = etree.fromstring(document, parser=etree.XMLParser(resolve_entities=False, no_network=True))
    # canonical XML 1.0, which every reader has (.NET's SignedXml lacks C14N 1.1, signxml's default), and the one
    # a reference without transforms (XAdES's to its signed properties) is read with: signxml would digest
    # them with the signature's algorithm, and an exclusive one would then not verify
    signed = XAdESSigner(method=methods.enveloped, signature_algorithm=algorithm, digest_algorithm="sha256",
                         c14n_algorithm=INCLUSIVE_C14N).sign(
        root, key=found.key, cert=[_pem(found.certificate), *map(_pem, found.chain)], always_add_key_value=False)
    if stamper is not None:
        _timestamp_signature(signed, stamper)
    return etree.tostring(signed, xml_declaration=True, encoding="utf-8")


def _timestamp_signature(root, stamper) -> None:
    """XAdES-T: the signature's SignatureTimeStamp, an RFC 3161 token over its ds:SignatureValue (exclusive
    canonicalisation), as an unsigned property. SigningError when the authority gives none."""
    import base64

    from lxml import etree
    from pyhanko.sign.timestamps import TimestampRequestError

    from reports.examination import DS

    signature = root.find(f"{DS}Signature")
    value = etree.tostring(signature.find(f"{DS}SignatureValue"), method="c14n", exclusive=True)
    authority = _authority()
    try:
        token = outside_any_loop(asyncio.run, stamper.async_timestamp(hashlib.sha256(value).digest(), "sha256"))
    except (TimestampRequestError, ValueError) as error:
        raise SigningError(f"the timestamp authority {authority} gave no timestamp for the DCC ({error})") from None
    qualifying = signature.find(f"{DS}Object/{{{XADES}}}QualifyingProperties")
    unsigned = etree.SubElement(etree.SubElement(qualifying, f"{{{XADES}}}UnsignedProperties"),
                                f"{{{XADES}}}UnsignedSignatureProperties")
    stamp = etree.SubElement(unsigned, f"{{{XADES}}}SignatureTimeStamp", Id=f"{signature.get('Id')}-TimeStamp")
    etree.SubElement(stamp, f"{DS}CanonicalizationMethod", Algorithm=EXCLUSIVE_C14N)
    etree.SubElement(stamp, f"{{{XADES}}}EncapsulatedTimeStamp").text = base64.b64encode(token.dump()).decode()


def seal(pdf: bytes, dcc: bytes, *, number: str, revision: int, issued_at: datetime.datetime) -> tuple[bytes, bytes]:
    """The issued PDF with its DCC attached, both signed when a key is installed: (pdf, dcc)."""
    document = signed_dcc(dcc)
    return attach_and_sign(pdf, document, number=number, revision=revision, issued_at=issued_at), document


def signed_dcc(dcc: bytes) -> bytes:
    """The DCC as it is issued: signed when a key is installed (its SHA-256 is printed on the PDF's page 1,
    so it is signed before the PDF is typeset)."""
    found = credentials()
    return dcc if found is None else sign_dcc(dcc, found, timestamper())


def attach_and_sign(pdf: bytes, dcc: bytes, *, number: str, revision: int, issued_at: datetime.datetime) -> bytes:
    """The PDF with the issued DCC attached (``DCC_FILE_NAME``), signed over all of it when a key is installed."""
    from pyhanko.pdf_utils import embed, generic
    from pyhanko.pdf_utils.incremental_writer import IncrementalPdfFileWriter
    from pyhanko.sign import fields, signers
    from pyhanko.sign.general import SigningError as SigningFailure
    from pyhanko.sign.signers.pdf_signer import DSSContentSettings, TimestampDSSContentSettings
    from pyhanko.sign.timestamps import TimestampRequestError
    from pyhanko_certvalidator.errors import PathBuildingError, PathValidationError

    from reports.dcc import SCHEMA_VERSION

    found = credentials()
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf))
    data = embed.EmbeddedFileObject.from_file_data(
        writer, data=dcc, mime_type="application/xml",
        params=embed.EmbeddedFileParams(creation_date=issued_at, modification_date=issued_at))
    embed.embed_file(writer, embed.FileSpec(
        file_spec_string=DCC_FILE_NAME, file_name=DCC_FILE_NAME, embedded_data=data,
        description=f"Digital Calibration Certificate (PTB DCC {SCHEMA_VERSION}) of {number} revision {revision}",
        af_relationship=generic.pdf_name("/Alternative")))
    out = io.BytesIO()
    if found is None:
        writer.write(out)
        return out.getvalue()
    level = signing_keys.signature_level()
    if level not in signing_keys.LEVELS:
        raise SigningError(f"SIGNATURE_LEVEL {level!r} is none of {', '.join(signing_keys.LEVELS)}")
    stamper = timestamper()
    long_term = level in ("B-LT", "B-LTA")
    metadata = signers.PdfSignatureMetadata(
        field_name="LaboratorySignature", md_algorithm="sha256", subfilter=fields.SigSeedSubFilter.PADES,
        name=settings.LAB_NAME, reason=f"Certificate {number} revision {revision}, issued by {settings.LAB_NAME}",
        location=settings.LAB_ADDRESS.splitlines()[0] if settings.LAB_ADDRESS else None,
        embed_validation_info=long_term, use_pades_lta=level == "B-LTA",
        validation_context=_revocation_context(found) if long_term else None,
        # the document timestamp's own data goes in before it, so that it covers the whole file (without VRI
        # dictionaries, which PAdES baseline does not ask for and which can only follow their timestamp)
        dss_settings=DSSContentSettings(include_vri=False, next_ts_settings=TimestampDSSContentSettings(
            include_vri=False, update_before_ts=True)))
    # in the file's hexadecimal digits: two per byte of DER
    reserved = 2 * (SIGNATURE_SLACK_BYTES + sum(len(_der(c)) for c in (found.certificate, *found.chain))
                    + (TIMESTAMP_SLACK_BYTES if stamper is not None else 0))
    authority = _authority()
    try:
        outside_any_loop(signers.sign_pdf, writer, metadata, signer=_pdf_signer(found), output=out,
                         bytes_reserved=reserved, timestamper=stamper)
    except SigningFailure as error:  # pyHanko's check of the signer's chain, with its revocation data
        raise SigningError(f"the signer's certificate cannot be shown valid with its revocation data "
                           f"({_said(error.__cause__ or error)})") from None
    except (PathValidationError, PathBuildingError) as error:  # and of the timestamp's, once it came
        raise SigningError(f"the timestamp authority {authority} gave a timestamp the laboratory's check does "
                           f"not accept ({_said(error)})") from None
    except (TimestampRequestError, ValueError) as error:  # no answer, or no timestamp in it
        raise SigningError(f"the timestamp authority {authority} gave no timestamp ({error})") from None
    if stamper is not None:
        _check_own_timestamp(out.getvalue(), authority, level)
    return out.getvalue()


def _said(error: Exception) -> str:
    """An error of pyHanko's validator in a sentence (its message, else its kind)."""
    return str(error).strip() or type(error).__name__


def _revocation_context(found: Credentials):
    """What validates the signer's chain and the timestamp's before signing, and gathers the revocation data
    embedded in the /DSS (PAdES-B-LT): the trust roots, the CRLs of SIGNING_CRL_FILE, else those the
    certificates name, fetched. A certificate that names where its status is said must have it ("hard-fail")."""
    from pyhanko_certvalidator import ValidationContext

    roots = trust_roots()
    lists = signing_keys.revocation_lists()
    return ValidationContext(trust_roots=[_asn1(c) for c in {*roots, *signing_keys.timestamp_roots(roots)}],
                             other_certs=[_asn1(c) for c in found.chain], crls=lists,
                             allow_fetching=not lists, revocation_mode="hard-fail")


def _check_own_timestamp(pdf: bytes, authority: str, level: str) -> None:
    """The signed PDF as the verify page will judge it: its timestamp intact over this signature and from an
    authority the laboratory trusts (a token of another authority, replayed from another signature, or one
    whose root is not in the trust roots would leave every certificate untrusted once its signer expires),
    and the level asked for reached (the revocation data, the document timestamp over the whole file)."""
    from reports.examination import examine_file

    roots = trust_roots()
    found = Examination.from_dict(outside_any_loop(
        examine_file, pdf, [_pem(c) for c in roots], [_pem(c) for c in signing_keys.timestamp_roots(roots)],
        crls=_crls()))
    said = "; ".join(found.problems)
    if found.timestamped_at is None:
        raise SigningError(f"the timestamp authority {authority} gave a timestamp the laboratory's check does "
                           f"not accept ({said or 'no timestamp is found in the signature'}); nothing was issued")
    if found.level != level or not found.genuine_signature:
        raise SigningError(f"the signed PDF reaches PAdES-{found.level}, not the {level} asked for "
                           f"(SIGNATURE_LEVEL){f': {said}' if said else ''}; nothing was issued")


def _crls() -> list[str]:
    """The laboratory's CRLs (SIGNING_CRL_FILE) as the examination takes them: base64 DER."""
    import base64

    return [base64.b64encode(data).decode() for data in signing_keys.revocation_lists()]


# -- checking a file --------------------------------------------------------------------------------------

def examine(data: bytes, at: datetime.datetime | None = None) -> Examination:
    """Check a PDF or DCC file offline against the laboratory's trust roots (reports/examination.py), at the
    moment ``at`` (default now), in a child process with limits on its CPU time and memory
    (common/confined.py). Never raises on what a visitor uploads: a file whose check hits the limits is
    "could not be checked"."""
    problems = []
    try:
        trusted = trust_roots()
    except SigningError as error:
        trusted = []
        problems.append(f"the laboratory's trust roots cannot be read: {error}")
    roots = [_pem(c) for c in trusted]
    try:
        stamps = [_pem(c) for c in signing_keys.timestamp_roots(trusted)]
    except SigningError as error:
        stamps = []
        problems.append(f"the trust roots of timestamps cannot be read: {error}")
    try:
        crls = _crls()
    except SigningError as error:
        crls = []
        problems.append(f"the laboratory's CRLs cannot be read: {error}")
    try:
        found = Examination.from_dict(confined.run(
            "reports.examination:examine_file", data, roots=roots, timestamp_roots=stamps, crls=crls,
            at=at.isoformat() if at else "", cpu_seconds=settings.FILE_CHECK_CPU_SECONDS,
            memory_bytes=settings.FILE_CHECK_MEMORY_MB * 2**20))
    except confined.Unchecked as reason:
        found = Examination(kind=kind_of(data), sha256=hashlib.sha256(data).hexdigest(), unchecked=str(reason))
        problems.append(f"the file could not be checked: {reason}")
    found.problems[:0] = problems
    return found
