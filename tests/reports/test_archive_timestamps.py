"""Signatures that outlive their signer's revocation (#33, 1): PAdES-B-LT and B-LTA.

Every issued PDF carries, after the laboratory's signature, the revocation data of its certificates (a /DSS
with the demo CA's CRL, SIGNING_CRL_FILE) and a document timestamp over the whole file. A verification reads
the file's /DSS and the laboratory's newest CRLs: a signer revoked after the signature's timestamp leaves it
genuine, one revoked before does not. What follows the signature may be validation data and document
timestamps only: anything else, even under a trusted document timestamp, is "added after signing".

Each verdict is read through the project's own code: the verify page, ``verify_certificate``,
``reports.signing.examine``; the files are the issue's own (``factories.issue``) or built from them with
pyHanko, as an outsider would.
"""

import datetime
import io
import shutil

import pytest
from cryptography import x509
from django.core.files.uploadedfile import SimpleUploadedFile
from django.core.management import call_command
from django.urls import reverse

from reports import demo_keys, signing, signing_keys
from tests.reports.certomancer_pki import ROOT, served

# One issued certificate for the tests that read it (``certificate_world``); the issue refused to a revoked
# signer is tests/reports/test_revoked_signer.py, in a module of its own.
world = pytest.mark.usefixtures("certificate_world")

NOT_WHOLE = "the signature does not cover the whole file: something was added after signing"


def _reader(pdf: bytes):
    from pyhanko.pdf_utils.reader import PdfFileReader

    return PdfFileReader(io.BytesIO(pdf))


def _verify_command(pdf: bytes, tmp_path, *at: str) -> tuple[int, str]:
    path = tmp_path / "c.pdf"
    path.write_bytes(pdf)
    out = io.StringIO()
    try:
        call_command("verify_certificate", str(path), *(["--at", at[0]] if at else []), stdout=out)
        return 0, out.getvalue()
    except SystemExit as exit_:
        return exit_.code, out.getvalue()


@world
def test_the_issued_pdf_carries_its_revocation_data_and_a_document_timestamp_over_the_whole_file(issued, client):
    """pyHanko reads, in the issued PDF: a /DSS holding the demo CA's CRL (the one SIGNING_CRL_FILE names) and
    the signer's chain; one document timestamp, from the demo authority, whose byte range ends at the end of
    the file. The verify page says PAdES-B-LTA, the revocation data and the document timestamp."""
    from pyhanko.sign.validation.dss import DocumentSecurityStore

    pdf = bytes(issued.pdf)
    reader = _reader(pdf)
    store = DocumentSecurityStore.read_dss(reader)
    held = [x509.load_der_x509_crl(ref.get_object().data) for ref in store.crls]
    [installed] = signing_keys.revocation_lists()
    assert x509.load_der_x509_crl(installed) in held
    chain = {c.dump() for c in store.load_certs()}
    assert signing._asn1(signing.credentials().certificate).dump() in chain
    [archive] = reader.embedded_timestamp_signatures
    start, length = list(archive.byte_range)[2:]
    signed = reader.embedded_regular_signatures[0].signed_revision
    assert start + length == len(pdf) and archive.signed_revision > signed
    found = signing.examine(pdf)
    assert found.level == "B-LTA" and found.genuine_signature and found.problems == []
    assert abs((found.archived_at - issued.issued_at).total_seconds()) < 120
    page = " ".join(client.post(reverse("reports:verify", args=[issued.number]),
                                {"pdf": SimpleUploadedFile("c.pdf", pdf)}).content.decode().split())
    assert "Genuine." in page and "(PAdES-B-LTA)" in page
    assert "Revocation data: the status of its certificates when it was signed, in the file" in page
    assert f"Document timestamp: {found.archived_at:%Y-%m-%d %H:%M:%S} UTC, over the whole file" in page


def revoking(tmp_path, settings, when: datetime.datetime, *, issued_on: datetime.datetime | None = None) -> None:
    """The laboratory publishes a new CRL of its demo CA revoking the signer at ``when`` (issued at
    ``issued_on``, default now), and installs it as SIGNING_CRL_FILE."""
    from pathlib import Path

    folder = tmp_path / "ca"
    folder.mkdir(exist_ok=True)
    installed = Path(settings.SIGNING_CHAIN_FILE).parent
    for role in ("ca_key", "chain"):
        shutil.copy(installed / demo_keys.FILES[role], folder / demo_keys.FILES[role])
    serial = signing.credentials().certificate.serial_number
    settings.SIGNING_CRL_FILE = str(demo_keys.write_demo_crl(folder, ((serial, when),), now=issued_on))


@world
def test_a_signer_revoked_after_the_timestamp_stays_genuine_and_one_revoked_before_does_not(issued, client,
                                                                                              settings, tmp_path):
    """The CRL the laboratory publishes later lists the signer: revoked a day after the issue (the key lost
    then), the certificate is genuine on the page and for ``verify_certificate`` a week on; revoked an hour
    before its timestamp, it is not, and the reason names the day of revocation."""
    pdf = bytes(issued.pdf)
    stamped = signing.examine(pdf).timestamped_at
    week_on = (stamped + datetime.timedelta(days=7)).isoformat()
    revoking(tmp_path, settings, stamped + datetime.timedelta(days=1), issued_on=stamped + datetime.timedelta(days=2))
    later = signing.examine(pdf, at=stamped + datetime.timedelta(days=7))
    assert later.genuine_signature and not later.revoked, later.problems
    code, said = _verify_command(pdf, tmp_path, week_on)
    assert code == 0 and f"GENUINE: revision 0 of {issued.number}" in said
    before = stamped - datetime.timedelta(hours=1)
    revoking(tmp_path, settings, before, issued_on=stamped + datetime.timedelta(days=2))
    found = signing.examine(pdf, at=stamped + datetime.timedelta(days=7))
    assert not found.genuine_signature and found.revoked
    assert any(f"the signer's certificate was revoked on {before:%Y-%m-%d %H:%M} UTC" in p for p in found.problems)
    code, said = _verify_command(pdf, tmp_path, week_on)
    assert code == 1 and "NOT GENUINE" in said and "was revoked on" in said
    page = " ".join(client.post(reverse("reports:verify", args=[issued.number]),
                                {"pdf": SimpleUploadedFile("c.pdf", pdf)}).content.decode().split())
    assert "Not genuine" in page and f"was revoked on {before:%Y-%m-%d %H:%M} UTC" in page


# -- what follows the signature: validation data and document timestamps, nothing else ----------------------

def _signed_revision(pdf: bytes) -> bytes:
    """The issued PDF up to the end of the laboratory's signature (its revision, as signed)."""
    signature = _reader(pdf).embedded_regular_signatures[-1]
    start, length = list(signature.byte_range)[2:]
    return pdf[:start + length]


def _archived(pdf: bytes, change=None) -> bytes:
    """``pdf`` given, after ``change`` (a function of an incremental writer, in an update of its own), the
    laboratory's revocation data and a document timestamp of its own authority, as pyHanko adds them."""
    from asn1crypto import crl
    from pyhanko.pdf_utils.incremental_writer import IncrementalPdfFileWriter
    from pyhanko.sign import signers
    from pyhanko.sign.validation import dss

    if change is not None:
        writer = IncrementalPdfFileWriter(io.BytesIO(pdf))
        change(writer)
        out = io.BytesIO()
        writer.write(out)
        pdf = out.getvalue()
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf))
    dss.DocumentSecurityStore.supply_dss_in_writer(
        writer, None, certs=[signing._asn1(c) for c in signing.trust_roots()],
        crls=[crl.CertificateList.load(data) for data in signing_keys.revocation_lists()])
    out = io.BytesIO()
    signing.outside_any_loop(signers.PdfTimeStamper(signing.timestamper()).timestamp_pdf, writer, "sha256",
                             output=out)
    return out.getvalue()


def _annotated(writer) -> None:
    """A visible FreeText annotation on page 1 saying another focal length: what an outsider would add."""
    from pyhanko.pdf_utils import generic

    page_ref = writer.root["/Pages"]["/Kids"][0]
    page = page_ref.get_object()
    note = writer.add_object(generic.DictionaryObject({
        generic.pdf_name("/Type"): generic.pdf_name("/Annot"), generic.pdf_name("/Subtype"): generic.pdf_name(
            "/FreeText"), generic.pdf_name("/Rect"): generic.ArrayObject(map(generic.FloatObject, (50, 50, 300, 80))),
        generic.pdf_name("/Contents"): generic.pdf_string("CFL = 153.999 mm"),
        generic.pdf_name("/DA"): generic.pdf_string("/Helv 12 Tf 0 g")}))
    annotations = page.get("/Annots", generic.ArrayObject())
    page[generic.pdf_name("/Annots")] = generic.ArrayObject([*annotations, note])
    writer.update_container(page)


def _content_replaced(writer) -> None:
    """Page 1's content stream rewritten in place (the same object, new bytes)."""
    page = writer.root["/Pages"]["/Kids"][0].get_object()
    stream = page.raw_get("/Contents")
    content = stream.get_object()
    content._data = b"BT /F1 24 Tf 72 720 Td (CFL = 153.999 mm) Tj ET"
    content._encoded_data = None
    writer.mark_update(stream)


def _opens_with_an_action(writer) -> None:
    """The catalog given an /OpenAction (a viewer runs it on opening)."""
    from pyhanko.pdf_utils import generic

    writer.root[generic.pdf_name("/OpenAction")] = generic.DictionaryObject({
        generic.pdf_name("/S"): generic.pdf_name("/URI"), generic.pdf_name("/URI"): generic.pdf_string(
            "http://example.invalid/")})
    writer.update_root()


def _retitled(writer) -> None:
    """The XMP metadata's title changed in place (a PDF/A viewer shows it as the window's title), the writer's
    own update of the metadata turned off, as an outsider's tool would."""
    writer._update_meta = lambda: None
    metadata = writer.root.raw_get("/Metadata")
    stream = metadata.get_object()
    stream._data = stream.data.replace(b"<dc:title>", b"<dc:title>CFL 153.999 mm ", 1) \
        if b"<dc:title>" in stream.data else stream.data.replace(b"</rdf:RDF>", b"<!-- retitled --></rdf:RDF>", 1)
    stream._encoded_data = None
    writer.mark_update(metadata)


@world
def test_only_validation_data_and_document_timestamps_may_follow_the_signature(issued):
    """The signed revision re-archived as pyHanko archives it: genuine, PAdES-B-LTA. The same with, before
    the archive, an annotation on page 1, page 1's content rewritten, an action on opening, or the XMP title
    changed: each under a
    trusted document timestamp over the whole file, and each "added after signing", with what was added."""
    signed = _signed_revision(bytes(issued.pdf))
    control = signing.examine(_archived(signed))
    assert control.genuine_signature and control.level == "B-LTA" and control.problems == [], control.problems
    cases = {_annotated: "an added entry in /Annots that is not a document timestamp",
             _content_replaced: "changed",
             _opens_with_an_action: "a changed /OpenAction in the document's structure",
             _retitled: "changed XMP metadata"}
    for change, said in cases.items():
        found = signing.examine(_archived(signed, change))
        assert not found.intact and not found.genuine_signature and found.archived_at is None, change.__name__
        assert NOT_WHOLE in found.problems, (change.__name__, found.problems)
        assert any(p.startswith("after the signature the file was given") and said in p for p in found.problems), (
            change.__name__, found.problems)


@world
@pytest.mark.parametrize("attack, said", [
    ("redeclared_signature", "a changed /Contents, /Resources"),  # page 1 painted over, the signature re-declared
    ("hijack_timestamp_widget", "written again"),  # the issued timestamp's widget made a visible annotation
    ("javascript_on_timestamp_widget", "that is not a document timestamp"),
    ("content_under_new_generation", "changed"),
    ("xmp_rewritten", "changed XMP metadata"),
    ("info_dictionary", "another /Info in the trailer"),
    ("freed_with_generation_zero", ""),
])
def test_what_an_outsider_added_under_a_trusted_document_timestamp_is_added_after_signing(issued, client, attack,
                                                                                          said, tmp_path):
    """The outside tester's files (tests/reports/outsider_pdfs.py), each ending in a trusted document timestamp
    of the laboratory's own authority: none reads intact, on the verify page or for ``verify_certificate``."""
    import html

    from tests.reports import outsider_pdfs

    data = getattr(outsider_pdfs, attack)(bytes(issued.pdf), signing.timestamper())
    found = signing.examine(data)
    assert not found.intact and not found.genuine_signature and found.archived_at is None, (attack, found.problems)
    assert any(said in problem for problem in found.problems), (attack, found.problems)
    page = html.unescape(" ".join(client.post(reverse("reports:verify", args=[issued.number]),
                                              {"pdf": SimpleUploadedFile("c.pdf", data)}).content.decode().split()))
    assert "Not genuine" in page and "Signature: intact" not in page and "Document timestamp:" not in page
    code, printed = _verify_command(data, tmp_path)
    assert code == 1 and "NOT GENUINE" in printed and "Signature: intact" not in printed


@world
@pytest.mark.parametrize("attack", ["catalog_duplicate_pages_one_revision", "page_overlay_one_revision",
                                    "page_duplicate_contents", "widget_duplicate_subtype",
                                    "timestamp_with_signature_panel_text"])
def test_keys_given_twice_or_signature_panel_text_after_the_signature_are_added_after_signing(issued, attack):
    """The second outside tester's files (tests/reports/outsider_pdfs_2.py): a catalog, a page or a widget
    written again with a key twice (pyHanko reads the first value, poppler the last: a replaced document, an
    overlay, a visible box), and a document timestamp whose /V names a signer and a reason; each under a trusted
    document timestamp, none intact."""
    from tests.reports import outsider_pdfs_2

    found = signing.examine(getattr(outsider_pdfs_2, attack)(bytes(issued.pdf), signing.timestamper()))
    assert not found.intact and not found.genuine_signature and NOT_WHOLE in found.problems, (attack, found.problems)


@world
@pytest.mark.parametrize("renewal", ["legit_renewal", "legit_renewal_in_one"])
def test_an_archival_renewal_by_pyhanko_still_reads_intact(issued, renewal):
    """Revocation data added and a second document timestamp over the whole file (pyHanko), as an archival
    renewal does before the first authority's certificate expires: still intact, trusted, PAdES-B-LTA."""
    from tests.reports import outsider_pdfs_2

    found = signing.examine(getattr(outsider_pdfs_2, renewal)(bytes(issued.pdf), signing.timestamper()))
    assert found.genuine_signature and found.level == "B-LTA" and found.problems == [], (renewal, found.problems)


@world
def test_a_document_timestamp_that_does_not_reach_the_end_or_is_broken_vouches_for_nothing(issued):
    """Bytes appended after the document timestamp: not covered. A byte changed inside the document
    timestamp's token: it is not intact, and the signature is not called covered."""
    pdf = bytes(issued.pdf)
    appended = signing.examine(pdf + b"\n% appended after the document timestamp\n")
    assert not appended.intact and NOT_WHOLE in appended.problems
    archive = _reader(pdf).embedded_timestamp_signatures[-1]
    inside = list(archive.byte_range)[1] + 200  # within the hexadecimal digits of its /Contents
    broken = bytearray(pdf)
    broken[inside] = ord("0") if broken[inside] != ord("0") else ord("1")
    found = signing.examine(bytes(broken))
    assert not found.intact and found.archived_at is None and not found.genuine_signature
    assert "the document timestamp over the file is not intact or not from a trusted timestamp authority" \
        in found.problems


# -- a CA whose certificates name a CRL and an OCSP responder over HTTP: certomancer's, started by the test --

CERTOMANCER_PKI = """
external-url-prefix: "http://127.0.0.1:{port}"
keysets:
  lab:
    path-prefix: {keys}
    keys:
      root: {{path: root.key.pem}}
      signer: {{path: signer.key.pem}}
      lost: {{path: lost.key.pem}}
pki-architectures:
  lab:
    keyset: lab
    entity-defaults: {{country-name: DE, organization-name: Certomancer Test Laboratory}}
    entities:
      root: {{common-name: Test Laboratory Root}}
      signer: {{common-name: Test Laboratory Signer}}
      lost: {{common-name: Test Laboratory Lost Key}}
    certs:
""" + ROOT + """      signer: &signer
        subject: signer
        issuer: root
        validity: {{valid-from: "2020-01-01T00:00:00+0000", valid-to: "2050-01-01T00:00:00+0000"}}
        extensions:
          - id: key_usage
            critical: true
            smart-value: {{schema: key-usage, params: [digital_signature, non_repudiation]}}
          - id: crl_distribution_points
            smart-value: {{schema: crl-dist-url, params: {{crl-repo-names: [root]}}}}
          - id: authority_information_access
            smart-value: {{schema: aia-urls, params: {{ocsp-responder-names: [root-ocsp]}}}}
      lost:
        <<: *signer
        subject: lost
        revocation: {{revoked-since: "2021-06-01T00:00:00+0000", reason: key_compromise}}
    services:
      ocsp:
        root-ocsp: {{for-issuer: root, responder-cert: root, signing-key: root}}
      crl-repo:
        root: {{for-issuer: root, signing-key: root, simulated-update-schedule: "P90D"}}
"""


@pytest.fixture
def http_ca(tmp_path):
    """certomancer's CA with its CRL repository and OCSP responder on 127.0.0.1: a function that gives the key and
    certificate files of ``signer`` or ``lost`` (revoked in 2021), the root's PEM file, and the server."""
    with served(CERTOMANCER_PKI, "lab", ("root", "signer", "lost"), tmp_path / "pki") as pki:
        yield (lambda name: (str(pki.folder / f"{name}.key.pem"), str(pki.certificate(name)))), \
            pki.certificate("root"), pki


@world
def test_revocation_data_fetched_over_http_at_signing_checks_offline_and_a_revoked_signer_cannot_sign(
        issued, settings, http_ca):
    """A signer whose certificate names a CRL and an OCSP responder (certomancer's, over HTTP), and no
    SIGNING_CRL_FILE: signing fetches its status into the /DSS, and the PDF then checks genuine, PAdES-B-LTA,
    with the server stopped (offline, from the file alone). A signer revoked in 2021 cannot sign."""
    from asn1crypto import ocsp
    from pyhanko.sign.validation.dss import DocumentSecurityStore

    certified, root, server = http_ca
    settings.SIGNING_KEY_FILE, settings.SIGNING_CERT_FILE = certified("signer")
    settings.SIGNING_CHAIN_FILE, settings.SIGNING_CRL_FILE = str(root), ""
    unsigned = _signed_revision(bytes(issued.pdf))
    unsigned = unsigned[:unsigned.index(b"%%EOF") + len(b"%%EOF")] + b"\n"  # the PDF as typeset
    pdf = signing.attach_and_sign(unsigned, bytes(issued.dcc), number=issued.number, revision=0,
                                  issued_at=issued.issued_at)
    store = DocumentSecurityStore.read_dss(_reader(pdf))
    answers = [ocsp.OCSPResponse.load(ref.get_object().data) for ref in store.ocsps]
    crls = [x509.load_der_x509_crl(ref.get_object().data) for ref in store.crls]
    assert answers or crls
    assert all(a["response_status"].native == "successful" for a in answers)
    assert all(c.issuer.rfc4514_string().startswith("CN=Test Laboratory Root") for c in crls)
    settings.SIGNING_KEY_FILE, settings.SIGNING_CERT_FILE = certified("lost")
    with pytest.raises(signing_keys.SigningError, match="the signer's certificate cannot be shown valid with its "
                                                        "revocation data .*revoked"):
        signing.attach_and_sign(unsigned, bytes(issued.dcc), number=issued.number, revision=0,
                                issued_at=issued.issued_at)
    server.stop()  # what follows is offline: from the file alone
    found = signing.examine(pdf)
    assert found.genuine_signature and found.level == "B-LTA", found.problems
    assert found.signer.startswith("Test Laboratory Signer")


# -- the DCC's XML signature: XAdES-B-T ----------------------------------------------------------------------

XADES = "{http://uri.etsi.org/01903/v1.3.2#}"
DS = "{http://www.w3.org/2000/09/xmldsig#}"


def _tree(data: bytes):
    from lxml import etree

    return etree.fromstring(data)


def _bytes(root) -> bytes:
    from lxml import etree

    return etree.tostring(root, xml_declaration=True, encoding="utf-8")


@world
def test_the_issued_dcc_carries_its_signing_time_signer_digest_and_a_signature_timestamp(issued, client, tmp_path):
    """XAdES baseline: the signed properties hold the signing time and the SHA-256 of the signer's
    certificate; the unsigned one an RFC 3161 token of the demo authority over the signature value, read by
    asn1crypto. The verify page and ``verify_certificate`` say XAdES-B-T, and a week after the signer's
    certificate expires the DCC is still genuine, judged at its timestamp."""
    import base64
    import hashlib

    from asn1crypto import cms
    from lxml import etree

    document = bytes(issued.dcc)
    signature = _tree(document).find(f"{DS}Signature")
    signed = signature.find(f"{DS}Object/{XADES}QualifyingProperties/{XADES}SignedProperties/"
                            f"{XADES}SignedSignatureProperties")
    when = datetime.datetime.fromisoformat(signed.findtext(f"{XADES}SigningTime"))
    assert abs((when - issued.issued_at).total_seconds()) < 120
    digests = [d.text for d in signed.iterfind(f"{XADES}SigningCertificateV2/{XADES}Cert/{XADES}CertDigest/"
                                               f"{DS}DigestValue")]
    assert base64.b64encode(hashlib.sha256(signing._der(signing.credentials().certificate)).digest()).decode() \
        in digests
    encapsulated = signature.findtext(f".//{XADES}SignatureTimeStamp/{XADES}EncapsulatedTimeStamp")
    token = cms.ContentInfo.load(base64.b64decode(encapsulated))
    info = token["content"]["encap_content_info"]["content"].parsed
    value = etree.tostring(signature.find(f"{DS}SignatureValue"), method="c14n", exclusive=True)
    assert info["message_imprint"]["hashed_message"].native == hashlib.sha256(value).digest()
    found = signing.examine(document)
    assert found.genuine_signature and found.level == "B-T" and found.problems == []
    assert found.timestamped_by.endswith("DEMO timestamp authority") and found.signed_at == when
    page = " ".join(client.post(reverse("reports:verify", args=[issued.number]),
                                {"pdf": SimpleUploadedFile("c.xml", document)}).content.decode().split())
    assert "Genuine." in page and "(XAdES-B-T)" in page and f"on {when:%Y-%m-%d %H:%M:%S} UTC" in page
    after = signing.credentials().certificate.not_valid_after_utc + datetime.timedelta(days=7)
    code, said = _verify_command(document, tmp_path, after.isoformat())
    assert code == 0 and f"GENUINE: revision 0 of {issued.number}" in said and "(XAdES-B-T)" in said


@world
def test_a_dcc_without_its_timestamp_reads_untrusted_once_its_signer_expired(issued):
    """The same DCC with its unsigned timestamp taken out (all the signed bytes as issued): intact, trusted
    today, XAdES-B-B; after the signer's expiry untrusted, where the issued one stays genuine."""
    root = _tree(bytes(issued.dcc))
    qualifying = root.find(f"{DS}Signature/{DS}Object/{XADES}QualifyingProperties")
    qualifying.remove(qualifying.find(f"{XADES}UnsignedProperties"))
    bare = _bytes(root)
    today = signing.examine(bare)
    assert today.intact and today.trusted and today.level == "B-B" and today.timestamped_at is None
    after = signing.credentials().certificate.not_valid_after_utc + datetime.timedelta(days=7)
    later = signing.examine(bare, at=after)
    assert later.intact and not later.trusted and later.signer_out_of_date
    assert signing.examine(bytes(issued.dcc), at=after).genuine_signature


@world
def test_a_dcc_signer_revoked_after_its_timestamp_stays_genuine_and_before_not(issued, settings, tmp_path):
    """The laboratory's newest CRL (SIGNING_CRL_FILE) judged at the DCC's timestamp, as for the PDF."""
    document = bytes(issued.dcc)
    stamped = signing.examine(document).timestamped_at
    revoking(tmp_path, settings, stamped + datetime.timedelta(days=1), issued_on=stamped + datetime.timedelta(days=2))
    assert signing.examine(document, at=stamped + datetime.timedelta(days=7)).genuine_signature
    revoking(tmp_path, settings, stamped - datetime.timedelta(hours=1), issued_on=stamped + datetime.timedelta(days=2))
    found = signing.examine(document, at=stamped + datetime.timedelta(days=7))
    assert found.intact and not found.trusted and found.revoked and not found.genuine_signature
    assert any("the signer's certificate was revoked on" in problem for problem in found.problems)


@world
def test_what_the_xades_properties_may_not_hold(issued):
    """Outside the signed properties only the signature timestamp may stand: text, an element or a planted
    certificate part there reads "unsigned content"; a changed signing time breaks the signature; a token of
    another authority, or garbage, vouches for nothing (judged today)."""
    from lxml import etree

    def changed(edit) -> bytes:
        root = _tree(bytes(issued.dcc))
        edit(root.find(f"{DS}Signature/{DS}Object/{XADES}QualifyingProperties"))
        return _bytes(root)

    def text_in_unsigned(qualifying):
        qualifying.find(f"{XADES}UnsignedProperties").text = "CFL 153.999 mm"

    def element_in_unsigned(qualifying):
        etree.SubElement(qualifying.find(f"{XADES}UnsignedProperties/{XADES}UnsignedSignatureProperties"),
                         "{https://ptb.de/dcc}administrativeData").text = "planted"

    def element_beside(qualifying):
        etree.SubElement(qualifying, f"{XADES}UnsignedDataObjectProperties")

    for edit in (text_in_unsigned, element_in_unsigned, element_beside):
        found = signing.examine(changed(edit))
        assert not found.genuine_signature and not found.intact, edit.__name__
        assert "the DCC holds what its signature does not cover: unsigned content among the signature's " \
            "properties" in found.problems, (edit.__name__, found.problems)

    def later_signing_time(qualifying):
        when = qualifying.find(f".//{XADES}SigningTime")
        when.text = "2031-01-01T00:00:00+00:00"

    broken = signing.examine(changed(later_signing_time))
    assert not broken.intact and any("changed after it was signed" in p for p in broken.problems)

    def garbage_token(qualifying):
        qualifying.find(f".//{XADES}EncapsulatedTimeStamp").text = "bm90IGEgdG9rZW4="

    unread = signing.examine(changed(garbage_token))
    assert unread.intact and unread.timestamped_at is None and unread.level == "B-B"
    assert "the DCC's signature timestamp cannot be read (ValueError)" in unread.problems


@world
def test_a_dcc_signature_outside_xml_dsig_is_a_verdict_not_an_unfinished_check(issued):
    """An attribute XML-DSig does not allow on ds:SignedInfo (signxml's schema refuses it): not genuine, said as
    such, never "could not be checked" (the outside tester's case, there on ds:Signature, where it is now
    refused before as unsigned: tests/reports/test_outsider_3.py)."""
    root = _tree(bytes(issued.dcc))
    root.find(f"{DS}Signature/{DS}SignedInfo").set("note", "x")
    found = signing.examine(_bytes(root))
    assert not found.unchecked and not found.intact and not found.genuine_signature
    assert any(p.startswith("the DCC's signature is not an XML signature as XML-DSig defines it")
               for p in found.problems), found.problems
