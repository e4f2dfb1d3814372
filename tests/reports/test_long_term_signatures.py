"""Signatures that outlive their signer (#33, 1 in part): every PDF signature carries an RFC 3161 timestamp
(PAdES-B-T), and a timestamped signature is judged at the time its timestamp proves.

The suite's laboratory has the demo's timestamp authority (reports/demo_keys.py, in the process); the
signer's certificate is valid 5 years and the authority's 10, so "after the signer expired" is a day
between the two. Each verdict is read through the project's own code: the verify page, the
``verify_certificate`` command, ``reports.signing.examine`` (the confined check both use).
"""

import datetime
import io

import pytest
from cryptography import x509
from django.core.files.uploadedfile import SimpleUploadedFile
from django.core.management import call_command
from django.urls import reverse

from reports import demo_keys, signing, signing_keys
from reports.readiness import readiness
from reports.signing_keys import SigningError, credentials, local_authority
from tests.reports.certomancer_pki import ROOT, served


def _pdf_signature(data: bytes):
    from pyhanko.pdf_utils.reader import PdfFileReader

    return PdfFileReader(io.BytesIO(data)).embedded_regular_signatures[-1]


def _day_after_the_signer_expires() -> datetime.datetime:
    return credentials().certificate.not_valid_after_utc + datetime.timedelta(days=30)


def test_the_issued_pdf_carries_a_timestamp_of_the_demo_authority_and_the_verify_page_says_so(issued, client):
    """The token read by pyHanko itself (the signer's unsigned attribute signature-time-stamp-token), and
    its authority's certificate the demo's; the page names the time and the authority."""
    signature = _pdf_signature(bytes(issued.pdf))
    attributes = {attribute["type"].native for attribute in signature.signer_info["unsigned_attrs"]}
    assert "signature_time_stamp_token" in attributes
    authority = local_authority()
    assert "DEMO timestamp authority" in authority.subject
    page = client.post(reverse("reports:verify", args=[issued.number]),
                       {"pdf": SimpleUploadedFile("c.pdf", bytes(issued.pdf))}).content.decode()
    text = " ".join(page.split())
    assert "Genuine." in text
    stamped = issued.issued_at.astimezone(datetime.UTC)
    assert f"Timestamp: {stamped:%Y-%m-%d %H:}" in text and "DEMO timestamp authority" in text


def test_a_timestamped_signature_stays_genuine_after_its_signer_expires(issued, tmp_path):
    """``verify_certificate --at``: on a day past the signer's expiry the issued PDF is still genuine, its
    signer's certificate judged at the timestamp's time."""
    path = tmp_path / "c.pdf"
    path.write_bytes(bytes(issued.pdf))
    out = io.StringIO()
    call_command("verify_certificate", str(path), "--at", _day_after_the_signer_expires().isoformat(), stdout=out)
    said = out.getvalue()
    assert f"GENUINE: revision 0 of {issued.number}" in said
    assert "Signature: intact, trusted" in said and "judged as it was then (PAdES-B-LTA)" in said


def test_without_a_timestamp_the_same_signature_reads_as_untrusted_once_its_signer_expired(issued, settings):
    """PAdES-B-B (the laboratory's choice, SIGNATURE_LEVEL = B-B): trusted today, not after the signer's
    expiry. The PDF is the issued one re-sealed without a timestamp, by the project's signing code."""
    settings.SIGNATURE_LEVEL = "B-B"
    unsealed = _unsigned_revision(bytes(issued.pdf))
    plain = signing.attach_and_sign(unsealed, bytes(issued.dcc), number=issued.number, revision=0,
                                    issued_at=issued.issued_at)
    settings.SIGNATURE_LEVEL = "B-T"
    today, later = signing.examine(plain), signing.examine(plain, at=_day_after_the_signer_expires())
    assert today.genuine_signature and today.timestamped_at is None
    assert later.intact and not later.trusted and not later.genuine_signature
    stamped = signing.examine(bytes(issued.pdf), at=_day_after_the_signer_expires())
    assert stamped.genuine_signature and stamped.timestamped_at is not None


def test_past_the_authoritys_own_expiry_the_timestamp_no_longer_vouches(issued):
    """The limit of PAdES-B-T, said rather than hidden: once the timestamp authority's certificate has expired
    too, the timestamp is not trusted and the signature is judged on the day of checking (PAdES-B-LTA, a
    document timestamp renewed over it, is what would carry it further: not made yet)."""
    authority = local_authority().certificate.not_valid_after_utc
    found = signing.examine(bytes(issued.pdf), at=authority + datetime.timedelta(days=1))
    assert not found.genuine_signature and found.timestamped_at is None
    assert any("timestamp is not intact or not from a trusted timestamp authority" in p for p in found.problems)


def test_a_timestamp_from_an_authority_the_laboratory_does_not_trust_does_not_vouch(issued, settings, tmp_path):
    """Another authority's timestamp (a second demo TSA, not in the trust roots): intact but untrusted, so
    the signature is judged on the day of checking, and past the signer's expiry it is not genuine (PAdES-B-T).
    At B-LTA its document timestamp is that authority's too, and vouches for nothing after the signature."""
    other = demo_keys.make_demo_tsa(tmp_path / "other", "Somebody Else")
    trusted_tsa_chain = settings.TSA_CHAIN_FILE
    settings.TSA_KEY_FILE, settings.TSA_CERT_FILE, settings.TSA_CHAIN_FILE = (
        str(other["tsa_key"]), str(other["tsa_cert"]), str(other["tsa_chain"]))

    def sign():
        return signing.attach_and_sign(_unsigned_revision(bytes(issued.pdf)), bytes(issued.dcc),
                                       number=issued.number, revision=0, issued_at=issued.issued_at)

    archived = sign()
    settings.SIGNATURE_LEVEL = "B-T"
    foreign = sign()
    settings.TSA_CHAIN_FILE = trusted_tsa_chain  # the verifier trusts the laboratory's authority only
    found = signing.examine(archived)
    assert not found.intact and found.archived_at is None and found.level == "B-B"
    assert "the document timestamp over the file is not intact or not from a trusted timestamp authority" \
        in found.problems
    assert "Somebody Else" in x509.load_pem_x509_certificate(other["tsa_cert"].read_bytes()).subject.rfc4514_string()
    today = signing.examine(foreign)
    assert today.genuine_signature and today.timestamped_at is None
    assert any("timestamp is not intact or not from a trusted" in problem for problem in today.problems)
    assert not signing.examine(foreign, at=_day_after_the_signer_expires()).genuine_signature


def _unsigned_revision(pdf: bytes) -> bytes:
    """The PDF as typeset, before its DCC was attached and it was signed: the file's first revision, up to
    its first end-of-file marker (the signing appended two incremental updates after it: the signature, then
    the revocation data with the document timestamp)."""
    end = pdf.index(b"%%EOF") + len(b"%%EOF")
    assert pdf.count(b"%%EOF") == 3
    return pdf[:end] + b"\n"


def test_outside_a_demo_an_issue_needs_a_timestamp_authority_unless_the_lab_chose_b_b(calibration, settings):
    """Readiness says which level the certificate will get, and refuses, outside a demo, an issue without a
    timestamp authority of its own (a local key proves nothing to anyone else)."""
    def items():
        return {item.key: item for item in readiness(calibration).items}

    level = items()["signature_level"]
    assert not level.blocking and "PAdES-B-LTA, timestamped by" in level.reason and "DEMO timestamp" in level.reason
    assert "with the revocation data of its certificates and a document timestamp over them" in level.reason
    settings.LAB_DEMO, settings.LAB_ADDRESS = False, "1 Test Road, Test Town"
    assert items()["timestamp_local"].blocking
    settings.TSA_KEY_FILE = ""
    assert items()["timestamp_unset"].blocking and "TSA_URL" in items()["timestamp_unset"].fix
    settings.SIGNATURE_LEVEL = "B-B"
    chosen = items()["signature_level"]
    assert not chosen.blocking and "PAdES-B-B" in chosen.reason and "timestamp_unset" not in items()
    settings.SIGNATURE_LEVEL, settings.TSA_URL = "B-T", "http://127.0.0.1:9/tsa"
    named = items()["signature_level"]
    assert not named.blocking and "http://127.0.0.1:9/tsa" in named.reason and "PAdES-B-T," in named.reason
    settings.SIGNATURE_LEVEL = "B-LT+"
    assert items()["signature_level_unknown"].blocking and "B-B, B-T, B-LT, B-LTA" in items()[
        "signature_level_unknown"].reason
    settings.SIGNATURE_LEVEL, settings.LAB_DEMO, settings.TSA_URL, settings.TSA_KEY_FILE = "B-LTA", True, "", ""
    assert not items()["timestamp_unset"].blocking  # a demo without one is said, not refused


# -- a real timestamp authority over HTTP: certomancer's, started by the test ----------------------------

CERTOMANCER = """
external-url-prefix: "http://127.0.0.1:{port}"
keysets:
  lab-tsa:
    path-prefix: {keys}
    keys:
      root: {{path: root.key.pem}}
      tsa: {{path: tsa.key.pem}}
pki-architectures:
  lab-tsa:
    keyset: lab-tsa
    entity-defaults: {{country-name: DE, organization-name: Certomancer Test Timestamping}}
    entities:
      root: {{common-name: Test TSA Root}}
      tsa: {{common-name: Test Time Stamping Authority}}
    certs:
""" + ROOT + """      tsa:
        issuer: root
        validity: {{valid-from: "2020-01-01T00:00:00+0000", valid-to: "2050-01-01T00:00:00+0000"}}
        extensions:
          - id: key_usage
            critical: true
            smart-value: {{schema: key-usage, params: [digital_signature]}}
          - {{id: extended_key_usage, critical: true, value: [time_stamping]}}
    services:
      time-stamping:
        tsa: {{signing-key: tsa, signing-cert: tsa}}
"""


@pytest.fixture
def http_tsa(tmp_path):
    """certomancer's timestamp authority served over HTTP on 127.0.0.1: its URL and its root's PEM file."""
    with served(CERTOMANCER, "lab-tsa", ("root", "tsa"), tmp_path / "keys") as pki:
        yield f"{pki.url}/lab-tsa/tsa/tsa", pki.certificate("root")


def test_a_timestamp_authority_over_http_timestamps_the_signature(issued, settings, http_tsa):
    """TSA_URL: the signature's timestamp comes from certomancer's authority over RFC 3161 HTTP; with its root
    in TSA_TRUST_FILE the signature is judged at that timestamp (genuine after the signer's expiry), and the
    examination names the authority. Without its root in the trust, the laboratory's own check of what it
    signed refuses to issue it (every such certificate would read as untrusted once its signer expired); an
    authority that does not answer stops the signing with its URL."""
    url, root = http_tsa
    settings.TSA_URL, settings.TSA_KEY_FILE, settings.TSA_TRUST_FILE = url, "", str(root)

    def sign():
        return signing.attach_and_sign(_unsigned_revision(bytes(issued.pdf)), bytes(issued.dcc),
                                       number=issued.number, revision=0, issued_at=issued.issued_at)

    stamped = sign()
    found = signing.examine(stamped, at=_day_after_the_signer_expires())
    assert found.genuine_signature
    assert found.timestamped_by == "Test Time Stamping Authority (Certomancer Test Timestamping)"
    settings.TSA_TRUST_FILE = ""  # the laboratory's trust: not this authority's root
    assert not signing.examine(stamped, at=_day_after_the_signer_expires()).genuine_signature
    with pytest.raises(SigningError, match=f"the timestamp authority {url} gave a timestamp the laboratory's "
                                           "check does not accept"):
        sign()
    settings.TSA_URL = "http://127.0.0.1:9/tsa"  # nothing listens on the discard port
    with pytest.raises(SigningError, match="the timestamp authority http://127.0.0.1:9/tsa gave no timestamp"):
        sign()


# -- an authority that answers badly: the issue is refused with the reason, nothing saved (outside tester) ---

def _serve(app):
    """A WSGI app of the test's own on 127.0.0.1 (werkzeug, threads): (server, its URL)."""
    import threading

    from werkzeug.serving import make_server

    server = make_server("127.0.0.1", 0, app, threaded=True)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_port}/tsa"


def _answering(status: str, kind: str, body: bytes):
    def app(environ, respond):
        respond(status, [("Content-Type", kind)])
        return [body]
    return app


def _trickling(environ, respond):
    """One byte every 0.4 s: requests' timeout, which is per read, never fires."""
    import time

    respond("200 OK", [("Content-Type", "application/timestamp-reply")])

    def body():
        for _ in range(20):
            time.sleep(0.4)
            yield b"\x30"
    return body()


def _foreign(tmp_path):
    """A well-formed RFC 3161 answer, with the request's nonce, from an authority the laboratory does not trust
    (a man in the middle of plain HTTP could give it)."""
    import asyncio

    from asn1crypto import tsp

    other = demo_keys.make_demo_tsa(tmp_path / "mallory", "Mallory")
    stamper = signing._local_timestamper(signing_keys._load_authority(
        str(other["tsa_key"]), str(other["tsa_cert"]), str(other["tsa_chain"])))

    def app(environ, respond):
        request = tsp.TimeStampReq.load(environ["wsgi.input"].read(int(environ.get("CONTENT_LENGTH") or 0)))
        respond("200 OK", [("Content-Type", "application/timestamp-reply")])
        return [asyncio.run(stamper.async_request_tsa_response(request)).dump()]
    return app


@pytest.mark.parametrize("answer", ["refused", "garbage", "empty", "server error", "trickle", "foreign"])
def test_an_authority_that_answers_no_trusted_timestamp_refuses_the_issue_and_saves_nothing(
        answer, calibration, people, client, settings, tmp_path):
    """Through the issue page: the signatory reads why, no certificate is saved and no number is used; a
    foreign token (right nonce, wrong authority) is refused by the laboratory's own check of what it signed."""
    from reports.models import Certificate, CertificateCounter
    from tests.factories import PASSWORD, accepted, once

    apps = {"garbage": _answering("200 OK", "application/timestamp-reply", b"garbage"),
            "empty": _answering("200 OK", "application/timestamp-reply", b""),
            "server error": _answering("500 Internal Server Error", "text/html", b"<h1>oops</h1>"),
            "trickle": _trickling, "foreign": _foreign(tmp_path) if answer == "foreign" else None}
    server, url = _serve(apps[answer]) if answer != "refused" else (None, "http://127.0.0.1:9/tsa")
    settings.TSA_URL, settings.TSA_KEY_FILE, settings.TSA_TIMEOUT_S = url, "", 2
    try:
        accepted(calibration, people)
        client.force_login(people["signatory"])
        page = client.post(reverse("reports:issue", args=[calibration.pk]), {"password": PASSWORD, **once()},
                           follow=True)
    finally:
        if server is not None:
            server.shutdown()
    text = " ".join(page.content.decode().split())
    assert page.status_code == 200 and f"Not signed: the timestamp authority {url}" in text, text[-2000:]
    assert "Nothing was issued" in text
    if answer == "trickle":  # stopped at the deadline, not when the server ends its answer (8 s)
        assert "no whole answer within 2 s" in text
    assert not Certificate.objects.exists() and not CertificateCounter.objects.filter(last__gt=0).exists()
    calibration.refresh_from_db()
    assert calibration.status == "accepted"


def test_readiness_refuses_a_tsa_url_that_is_no_address_and_trust_roots_that_cannot_be_read(calibration, settings,
                                                                                              tmp_path):
    settings.TSA_KEY_FILE = ""
    for url in (" ", "ftp://tsa.example/", "tsa.example"):
        settings.TSA_URL = url
        found = {item.key: item for item in readiness(calibration).items}
        if url.strip():
            assert found["timestamp_unusable"].blocking and "not an http:// or https:// address" in \
                found["timestamp_unusable"].reason, url
        else:
            assert "timestamp_unusable" not in found and "timestamp_unset" in found
    settings.TSA_URL = "https://tsa.example/"
    garbage = tmp_path / "garbage.pem"
    garbage.write_text("not a certificate")
    for path in (str(tmp_path / "missing.pem"), str(garbage)):
        settings.TSA_TRUST_FILE = path
        item = {item.key: item for item in readiness(calibration).items}["timestamp_unusable"]
        assert item.blocking and "TSA_TRUST_FILE" in item.reason and path in item.reason


def test_unreadable_trust_roots_are_said_on_the_verify_page_never_a_500(issued, client, settings, tmp_path):
    garbage = tmp_path / "garbage.pem"
    garbage.write_text("not a certificate")
    for setting in ("TSA_TRUST_FILE", "SIGNING_TRUST_FILE"):
        setattr(settings, setting, str(garbage))
        page = client.post(reverse("reports:verify", args=[issued.number]),
                           {"pdf": SimpleUploadedFile("c.pdf", bytes(issued.pdf))})
        assert page.status_code == 200, setting
        assert f"{setting} {garbage}: not PEM certificates" in " ".join(page.content.decode().split())
        setattr(settings, setting, "")


def test_a_signer_out_of_date_is_said_as_such_and_at_takes_sane_days_only(issued, settings, tmp_path):
    """Without a timestamp that vouches, a signature judged after its signer's expiry is untrusted because of the
    date, and says so (not "another key"); --at refuses a day a calendar of this program cannot hold."""
    from django.core.management.base import CommandError

    settings.SIGNATURE_LEVEL = "B-B"
    plain = signing.attach_and_sign(_unsigned_revision(bytes(issued.pdf)), bytes(issued.dcc), number=issued.number,
                                    revision=0, issued_at=issued.issued_at)
    later = signing.examine(plain, at=_day_after_the_signer_expires())
    assert later.signer_out_of_date and any("was not valid on" in problem for problem in later.problems)
    assert not any("does not chain" in problem for problem in later.problems)
    from reports.selectors import examination_verdict

    assert "signer's certificate was not valid on the day it is judged at" in examination_verdict(later).summary
    assert not signing.examine(plain).signer_out_of_date
    path = tmp_path / "c.pdf"
    path.write_bytes(bytes(issued.pdf))
    for day in ("9999-12-31T23:59:59-05:00", "0001-01-01", "garbage"):
        with pytest.raises(CommandError, match="--at"):
            call_command("verify_certificate", str(path), "--at", day, stdout=io.StringIO())


def test_a_dcc_whose_signer_has_expired_is_intact_and_untrusted_for_its_dates_not_changed(db, settings, tmp_path):
    """The DCC's XML signature has no timestamp yet (XAdES-T is not made): once its signer's certificate has
    expired it is untrusted, and says why. It once read "the DCC was changed after it was signed" (signxml
    refused the expired certificate before it looked at the bytes): every DCC would have read as tampered
    with after 2031. A DCC changed after signing still reads so."""
    from reports.selectors import examination_verdict
    from reports.signing_keys import _load
    from tests.reports.test_verdict_mutants import unsigned_dcc

    then = datetime.datetime(2015, 1, 1, tzinfo=datetime.UTC)
    old = demo_keys.make_demo_signer(tmp_path / "old", "Old Lab", now=then, years=2)
    signed = signing.sign_dcc(unsigned_dcc(), _load(str(old["key"]), str(old["cert"]), str(old["chain"]), "", ""))
    settings.SIGNING_TRUST_FILE = str(old["chain"])  # its root trusted: only the dates stand in the way
    found = signing.examine(signed)
    assert found.intact and not found.trusted and found.signer_out_of_date
    today = datetime.datetime.now(datetime.UTC)
    assert found.problems == [f"the signer's certificate was not valid on {today:%Y-%m-%d} (it is valid from "
                              "2014-12-31 to 2016-12-31), and no trusted timestamp in the DCC's XML signature "
                              "proves it older"]
    assert "signer's certificate was not valid on the day it is judged at" in examination_verdict(found).summary
    changed = signed.replace(b"CAL-2026-0042-rev3", b"CAL-2026-0043-rev3", 1)
    assert changed != signed
    broken = signing.examine(changed)
    assert not broken.intact and any("changed after it was signed" in problem for problem in broken.problems)


@pytest.mark.parametrize("root_first", [False, True])
def test_the_signer_of_a_dcc_is_its_end_certificate_in_whatever_order_keyinfo_lists_them(db, settings, tmp_path,
                                                                                        root_first):
    """XML-DSig does not fix the order of KeyInfo's certificates (an outside tester's case: the root listed
    first). The signer is the certificate that issued none of the others: an expired one reads intact and
    untrusted for its dates, named as the signer, never "changed after it was signed" for being checked with
    the root's key."""
    from lxml import etree
    from signxml import XMLSigner, methods

    from reports.signing_keys import _load
    from tests.reports.test_verdict_mutants import unsigned_dcc

    old = demo_keys.make_demo_signer(tmp_path / "old", "Old Lab", now=datetime.datetime(2015, 1, 1,
                                                                                       tzinfo=datetime.UTC), years=2)
    found = _load(str(old["key"]), str(old["cert"]), str(old["chain"]), "", "")
    order = [found.chain[0], found.certificate] if root_first else [found.certificate, found.chain[0]]
    signed = etree.tostring(XMLSigner(
        method=methods.enveloped, signature_algorithm="ecdsa-sha256", digest_algorithm="sha256",
        c14n_algorithm="http://www.w3.org/2001/10/xml-exc-c14n#").sign(
        etree.fromstring(unsigned_dcc()), key=found.key, cert=[signing._pem(c) for c in order]),
        xml_declaration=True, encoding="utf-8")
    settings.SIGNING_TRUST_FILE = str(old["chain"])
    examined = signing.examine(signed)
    assert examined.intact and not examined.trusted and examined.signer_out_of_date
    assert examined.signer == "Old Lab (DEMO signer)"
