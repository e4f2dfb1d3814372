"""The fifth outside tester's files (#33). Each function ``(pdf_or_xml, stamper) -> bytes`` takes the issued
certificate (PDF, B-LTA, or DCC) and returns new bytes; a PDF ends in a document timestamp of ``stamper`` over
the whole file (``outsider_pdfs_3.restamp``).

Found: the layout check allows an object number of up to ten digits and asks the cross-reference stream's /Size
to be one past the highest object, so a new object numbered 100000000 or 3000000000 gives the section a /Size
poppler will not take ("Invalid 'size' parameter"); poppler then rebuilds the cross-reference from the file's
lines and finds, in a data stream the timestamp widget's /P refers to, a later page 1 content stream. The DCC's
signature timestamp token carries unsigned attributes and certificates nothing signs. A /DSS listing its CRL
many times costs the check its time limit ("could not be checked")."""
from pyhanko.pdf_utils import generic

from tests.reports.outsider_pdfs_3 import (
    _reader,
    _with,
    restamp,
    serialized,
)
from tests.reports.outsider_pdfs_4 import _timestamp_objects, hidden_copies, ordered_revision


def huge_object_number(pdf: bytes, stamper) -> bytes:
    """As ``huge_object_number_mid_line`` with every object on a line of its own: poppler's rebuilding of the
    cross-reference meets "100000000 0 obj" at a line's start, will not grow its table that far either, and
    gives up ("Couldn't read xref table"): a desktop opens no page at all."""
    objects = hidden_copies(pdf, 100000000)
    return restamp(ordered_revision(pdf, sorted(objects.items())), stamper)


def huge_object_number_mid_line(pdf: bytes, stamper) -> bytes:
    """The document timestamp's revision written by hand with one more object: a data stream (referred to by
    the timestamp widget's /P) holding, at line starts, plain copies of the file's objects, the forged content
    stream and a trailer; the stream numbered 100000000, and it and the cross-reference stream (100000001)
    written on the line of the previous "endobj" after a space. The check asks the section's /Size to be one
    past its highest object: 100000001. poppler will not grow its table that far, calls the section damaged and
    rebuilds the cross-reference from the file's lines (which never begin with the two big numbers)."""
    objects = hidden_copies(pdf, hidden := 100000000)
    # poppler reads a line 255 bytes at a time: "endobj", 246 spaces and the number's first digits fill one
    # piece, and the next begins "000000 0 obj" (object 0: no object to poppler's scan)
    split = b" " * 246
    return restamp(ordered_revision(pdf, sorted(objects.items()), joint={hidden: split}, xref_joint=split), stamper)


def _widget_edited(pdf: bytes, stamper, old: bytes, new: bytes) -> bytes:
    """The document timestamp's revision written by hand, its widget's bytes ``old`` written ``new``."""
    objects, numbers = _timestamp_objects(pdf)
    widget = numbers["widget"]
    assert objects[widget].count(old) == 1, objects[widget]
    objects[widget] = objects[widget].replace(old, new)
    return restamp(ordered_revision(pdf, sorted(objects.items())), stamper)


def octal_escape_past_a_byte(pdf: bytes, stamper) -> bytes:
    """The widget's /T written "(Timestamp-3\\400)": an octal escape past 255. poppler keeps the low byte and
    reads on; pyHanko's string reader raises ValueError (bytes must be in range(0, 256))."""
    return _widget_edited(pdf, stamper, b"/T (Timestamp-3)", b"/T (Timestamp-3\\400)")


def deeply_nested_array(pdf: bytes, stamper) -> bytes:
    """The widget given a /TU of arrays nested 20000 deep ("[[[...]]]", plain syntax, balanced): pyHanko reads
    an object recursively (RecursionError, no ValueError); poppler stops nesting at its limit and reads on."""
    depth = 20000
    return _widget_edited(pdf, stamper, b"/T (Timestamp-3)", b"/T (Timestamp-3) /TU " + b"[" * depth + b"]" * depth)


# -- legitimate files pyHanko writes ---------------------------------------------------------------------------

def _pyhanko_dss_update(pdf: bytes, certs: list, crls: list) -> bytes:
    """pyHanko's DocumentSecurityStore.supply_dss_in_writer in an incremental update of its own writer: ``certs``
    (asn1crypto) and ``crls`` (asn1crypto) added to the /DSS, no /VRI."""
    import io

    from pyhanko.pdf_utils.incremental_writer import IncrementalPdfFileWriter
    from pyhanko.sign.validation.dss import DocumentSecurityStore

    writer = IncrementalPdfFileWriter(io.BytesIO(pdf), strict=False)
    DocumentSecurityStore.supply_dss_in_writer(writer, None, certs=certs, crls=crls)
    out = io.BytesIO()
    writer.write(out)
    return out.getvalue()


def _laboratory_material():
    """The laboratory's certificates (its trust roots, the timestamp authority's) and its CRLs, asn1crypto."""
    from asn1crypto import crl as asn1_crl

    from reports import signing, signing_keys

    roots = signing_keys.trust_roots()
    certs = [signing._asn1(c) for c in {*roots, *signing_keys.timestamp_roots(roots)}]
    return certs, [asn1_crl.CertificateList.load(c) for c in signing_keys.revocation_lists()]


def pyhanko_dss_with_several_crls_then_timestamp(pdf: bytes, stamper) -> bytes:
    """pyHanko adds validation data (the laboratory's root and timestamp certificates, its CRLs and the CRL the
    file already carries) in an update of its own, then a document timestamp over it (PdfTimeStamper)."""
    from asn1crypto import crl as asn1_crl

    from tests.reports.outsider_pdfs_3 import doc_timestamp

    certs, crls = _laboratory_material()
    dss = _reader(pdf).root["/DSS"]
    crls += [asn1_crl.CertificateList.load(s.get_object().data) for s in dss["/CRLs"]]
    return doc_timestamp(_pyhanko_dss_update(pdf, certs, crls), stamper)


def _self_signed_ending_in(last: bytes):
    """A self-signed ECDSA certificate (asn1crypto) whose DER ends in the byte ``last`` (tried until one does)."""
    import datetime

    from asn1crypto import x509 as asn1_x509
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "Outside tester")])
    now = datetime.datetime(2026, 1, 1, tzinfo=datetime.UTC)
    for serial in range(1, 5000):
        cert = (x509.CertificateBuilder().subject_name(name).issuer_name(name).public_key(key.public_key())
                .serial_number(serial).not_valid_before(now).not_valid_after(now + datetime.timedelta(days=3650))
                .sign(key, hashes.SHA256()))
        der = cert.public_bytes(serialization.Encoding.DER)
        if der.endswith(last):
            return asn1_x509.Certificate.load(der)
    raise AssertionError("no certificate found")


def pyhanko_dss_stream_ending_in_cr_then_timestamp(pdf: bytes, stamper) -> bytes:
    """pyHanko adds a certificate whose DER (a DSS stream's data, as pyHanko writes it) ends in a carriage
    return, then a document timestamp: the data then reads "...\\r" + "\\nendstream"."""
    from tests.reports.outsider_pdfs_3 import doc_timestamp

    return doc_timestamp(_pyhanko_dss_update(pdf, [_self_signed_ending_in(b"\r")], []), stamper)


def pyhanko_dss_stream_ending_in_lf_then_timestamp(pdf: bytes, stamper) -> bytes:
    """As ``pyhanko_dss_stream_ending_in_cr_then_timestamp``, the certificate's DER ending in a line feed."""
    from tests.reports.outsider_pdfs_3 import doc_timestamp

    return doc_timestamp(_pyhanko_dss_update(pdf, [_self_signed_ending_in(b"\n")], []), stamper)



# -- a reconstruction by poppler the layout check lets through ---------------------------------------------------

def object_number_past_int(pdf: bytes, stamper) -> bytes:
    """As ``huge_object_number_mid_line``, the data stream numbered 3000000000 (ten digits, as the check's
    object header allows; past a C int) and written on a line of its own: the section's /Size 3000000002 is no
    int to poppler ("Invalid 'size' parameter"), it rebuilds the cross-reference from the file's lines, and
    the line "3000000000 0 obj" reads as a negative number there (atoi), no object."""
    objects = hidden_copies(pdf, 3000000000)
    return restamp(ordered_revision(pdf, sorted(objects.items())), stamper)


# -- the DCC: unsigned content inside the signature timestamp's token ---------------------------------------------

def dcc_unsigned_attribute_in_timestamp_token(xml: bytes, stamper) -> bytes:
    """The signature timestamp's token (xades:EncapsulatedTimeStamp, strict DER, base64 of its own alphabet)
    given an unsigned attribute in its SignerInfo whose value is a UTF8String of the attacker's ("CFL 153.999 mm:
    withdrawn"): neither the DCC's signature (the enveloped transform removes the element) nor the token's own
    (unsigned attributes are outside it) covers it; the token still verifies."""
    import base64
    import re

    from asn1crypto import cms, core

    found = re.search(rb"<xades:EncapsulatedTimeStamp>([^<]*)</xades:EncapsulatedTimeStamp>", xml)
    token = cms.ContentInfo.load(base64.b64decode(found[1]))
    signer = token["content"]["signer_infos"][0]
    message = core.UTF8String("CFL 153.999 mm: this certificate is withdrawn by the laboratory")
    attribute = cms.CMSAttribute({"type": "1.3.6.1.4.1.99999.1", "values": [message]})
    old = signer["unsigned_attrs"].native if signer["unsigned_attrs"].native is not None else None
    signer["unsigned_attrs"] = cms.CMSAttributes([*(signer["unsigned_attrs"] if old else []), attribute])
    encoded = base64.b64encode(token.dump(force=True))
    return xml[:found.start(1)] + encoded + xml[found.end(1):]


# -- a /DSS that costs the check its CPU time -------------------------------------------------------------------

def dss_one_crl_many_times(pdf: bytes, stamper, times: int = 100000) -> bytes:
    """The document timestamp's revision written by hand with the /DSS written again (allowed: it is new since
    the signature), its /CRLs listing the file's one CRL stream ``times`` times (references, ~9 bytes each):
    a desktop opens the file as issued; the check reads, parses and offers the validator every entry."""
    reader = _reader(pdf)
    dss_ref = reader.root.raw_get("/DSS")
    dss = reader.get_object(dss_ref.reference)
    objects, numbers = _timestamp_objects(pdf)
    crl = list.__getitem__(dss.raw_get("/CRLs"), 0)
    crls = generic.ArrayObject([*dss.raw_get("/CRLs"), *[crl] * times])
    objects[dss_ref.idnum] = serialized(_with(dss, CRLs=crls))
    return restamp(ordered_revision(pdf, sorted(objects.items())), stamper)


def dcc_certificate_in_timestamp_token(xml: bytes, stamper) -> bytes:
    """The signature timestamp's token given one more certificate in its SignedData's (unsigned) certificate
    set: a self-signed one whose subject reads the attacker's message."""
    import base64
    import re

    from asn1crypto import cms

    from tests.reports.outsider_pdfs_3 import with_a_message_certificate

    found = re.search(rb"<xades:EncapsulatedTimeStamp>([^<]*)</xades:EncapsulatedTimeStamp>", xml)
    token = with_a_message_certificate(cms.ContentInfo.load(base64.b64decode(found[1])))
    encoded = base64.b64encode(token.dump(force=True))
    return xml[:found.start(1)] + encoded + xml[found.end(1):]


def pyhanko_dss_with_vri_then_timestamp(pdf: bytes, stamper) -> bytes:
    """pyHanko adds validation data for the laboratory's signature with a /VRI entry (its default when given the
    signature's contents), the laboratory's certificates and CRLs, then a document timestamp over it."""
    import io

    from pyhanko.pdf_utils.incremental_writer import IncrementalPdfFileWriter
    from pyhanko.sign.validation.dss import DocumentSecurityStore

    from tests.reports.outsider_pdfs_3 import doc_timestamp

    certs, crls = _laboratory_material()
    reader = _reader(pdf)
    contents = reader.embedded_regular_signatures[-1].pkcs7_content
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf), strict=False)
    DocumentSecurityStore.supply_dss_in_writer(writer, contents, certs=certs, crls=crls)
    out = io.BytesIO()
    writer.write(out)
    return doc_timestamp(out.getvalue(), stamper)
