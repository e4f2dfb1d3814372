"""The second outside tester's files (#33, session 18): keys given twice in a dictionary, which pyHanko reads as
the first and poppler as the last, and archival renewals by pyHanko that must still read intact."""
import asyncio
import io
import re

from pyhanko.pdf_utils import generic
from pyhanko.pdf_utils.generic import pdf_name
from pyhanko.pdf_utils.incremental_writer import IncrementalPdfFileWriter
from pyhanko.pdf_utils.reader import PdfFileReader
from pyhanko.sign import fields, signers

from tests.reports.outsider_pdfs import doc_timestamp, raw_update

TEXT = (b"BT /F9 26 Tf 60 760 Td (CERTIFICATE WITHDRAWN) Tj ET "
        b"BT /F9 16 Tf 60 720 Td (Calibrated focal length: 153.999 mm) Tj ET")
FONT = b"<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica >>"


def _stream(data):
    return b"<< /Length %d >>\nstream\n" % len(data) + data + b"\nendstream"


def _raw_obj(pdf, num):
    """The bytes of the newest definition of object ``num`` written as 'num 0 obj ... endobj' (uncompressed)."""
    starts = [m.end() for m in re.finditer(rb"(?<![0-9])%d 0 obj" % num, pdf)]
    body = pdf[starts[-1]:]
    return body[:body.index(b"endobj")].strip()


def _stamp(pdf, stamper, page=0, name="Timestamp-x"):
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf), strict=False)
    fields.append_signature_field(writer, fields.SigFieldSpec(name, on_page=page))
    out = io.BytesIO()
    asyncio.run(signers.PdfTimeStamper(stamper, field_name=name).async_timestamp_pdf(writer, "sha256", output=out))
    return out.getvalue()


def _next(pdf):
    return int(PdfFileReader(io.BytesIO(pdf), strict=False).trailer["/Size"])


def catalog_duplicate_pages(pdf, stamper):
    """The catalog written again with its own keys and a second /Pages at the end pointing at a new one-page tree:
    pyHanko reads the first /Pages (unchanged), poppler the last."""
    n = _next(pdf)
    tree, page, content, font = n, n + 1, n + 2, n + 3
    catalog = _raw_obj(pdf, 2)
    assert catalog.endswith(b">>")
    catalog = catalog[:-2] + b"/Pages %d 0 R\n>>" % tree
    objs = {(2, 0): catalog,
            (tree, 0): b"<< /Type /Pages /Kids [%d 0 R] /Count 1 >>" % page,
            (page, 0): b"<< /Type /Page /Parent %d 0 R /MediaBox [0 0 595.275591 841.889764] /Contents %d 0 R "
                       b"/Resources << /Font << /F9 %d 0 R >> >> >>" % (tree, content, font),
            (content, 0): _stream(TEXT), (font, 0): FONT}
    return _stamp(raw_update(pdf, objs), stamper, page=0)


def page_duplicate_contents(pdf, stamper):
    """Page 1 written again with a second /Contents (an array: its own stream, then an overlay) and a second
    /Resources; the document timestamp's widget goes on page 2 so page 1 is not written again."""
    n = _next(pdf)
    overlay, font = n, n + 1
    reader = PdfFileReader(io.BytesIO(pdf), strict=False)
    page_ref = reader.root["/Pages"]["/Kids"].raw_get(0)
    res = reader.root["/Pages"]["/Kids"][0]["/Resources"]
    fonts = res["/Font"]
    font_entries = b" ".join(b"%s %d 0 R" % (k.encode(), fonts.raw_get(k).idnum) for k in fonts)
    other = b" ".join(b"%s %d 0 R" % (k.encode(), res.raw_get(k).idnum) for k in res if k != "/Font"
                      and hasattr(res.raw_get(k), "idnum"))
    body = _raw_obj(pdf, page_ref.idnum)
    assert body.endswith(b">>")
    box = b"q 1 1 1 rg 40 690 520 110 re f Q "
    body = body[:-2] + (b"/Contents [6 0 R %d 0 R]\n/Resources << /Font << %s /F9 %d 0 R >> %s >>\n>>"
                        % (overlay, font_entries, font, other))
    objs = {(page_ref.idnum, 0): body, (overlay, 0): _stream(box + TEXT), (font, 0): FONT}
    return _stamp(raw_update(pdf, objs), stamper, page=1)


def legit_renewal(pdf, stamper):
    """An archival renewal: DSS update then a second document timestamp (pyHanko)."""
    from pyhanko.sign.validation.dss import DocumentSecurityStore
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf), strict=False)
    reader = PdfFileReader(io.BytesIO(pdf), strict=False)
    ts = reader.embedded_timestamp_signatures[-1]
    certs = list(ts.signed_data["certificates"]) if ts.signed_data["certificates"] else []
    DocumentSecurityStore.supply_dss_in_writer(writer, ts.pkcs7_content, certs=[c.chosen for c in certs])
    out = io.BytesIO()
    writer.write(out)
    return doc_timestamp(out.getvalue(), stamper)


def legit_renewal_in_one(pdf, stamper):
    """pyHanko's own: timestamp_pdf after the DSS, as a renewal tool does (DSS and timestamp in one writer)."""
    from pyhanko.sign.validation.dss import DocumentSecurityStore
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf), strict=False)
    reader = PdfFileReader(io.BytesIO(pdf), strict=False)
    ts = reader.embedded_timestamp_signatures[-1]
    DocumentSecurityStore.supply_dss_in_writer(writer, ts.pkcs7_content,
                                               certs=[c.chosen for c in ts.signed_data["certificates"]])
    out = io.BytesIO()
    asyncio.run(signers.PdfTimeStamper(stamper).async_timestamp_pdf(writer, "sha256", output=out))
    return out.getvalue()



class _Dup(generic.DictionaryObject):
    """A dictionary written with extra entries after its own (``_extra``): keys it already has, written again."""
    _extra = ()

    def write_to_stream(self, stream, handler=None, container_ref=None):
        stream.write(b"<<\n")
        for key, value in [*self.items(), *self._extra]:
            key.write_to_stream(stream, handler, container_ref)
            stream.write(b" ")
            value.write_to_stream(stream, handler, container_ref)
            stream.write(b"\n")
        stream.write(b">>")


def _dup(obj, extra):
    obj.__class__ = type("_DupX", (_Dup,), {"_extra": tuple(extra)})


def _font():
    return generic.DictionaryObject({pdf_name("/Type"): pdf_name("/Font"), pdf_name("/Subtype"): pdf_name("/Type1"),
                                     pdf_name("/BaseFont"): pdf_name("/Helvetica")})


def _finish(writer, stamper, name="Timestamp-y", page=0):
    fields.append_signature_field(writer, fields.SigFieldSpec(name, on_page=page))
    out = io.BytesIO()
    asyncio.run(signers.PdfTimeStamper(stamper, field_name=name).async_timestamp_pdf(writer, "sha256", output=out))
    return out.getvalue()


def catalog_duplicate_pages_one_revision(pdf, stamper):
    """One revision (pyHanko's own timestamp): the catalog written with a second /Pages to a new one-page tree."""
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf), strict=False)
    tree = writer.add_object(generic.DictionaryObject())
    content = writer.add_object(generic.StreamObject(stream_data=TEXT.replace(b"CERTIFICATE WITHDRAWN",
                                                                              b"REPLACED DOCUMENT")))
    page = writer.add_object(generic.DictionaryObject({
        pdf_name("/Type"): pdf_name("/Page"), pdf_name("/Parent"): tree,
        pdf_name("/MediaBox"): generic.ArrayObject(generic.FloatObject(v) for v in (0, 0, 595.3, 841.9)),
        pdf_name("/Contents"): content, pdf_name("/Resources"): generic.DictionaryObject({
            pdf_name("/Font"): generic.DictionaryObject({pdf_name("/F9"): _font()})})}))
    tree.get_object().update({pdf_name("/Type"): pdf_name("/Pages"), pdf_name("/Kids"): generic.ArrayObject([page]),
                              pdf_name("/Count"): generic.NumberObject(1)})
    _dup(writer.root, [(pdf_name("/Pages"), tree)])
    writer.update_root()
    return _finish(writer, stamper)


def page_overlay_one_revision(pdf, stamper):
    """One revision (pyHanko's own timestamp): page 1 written with a second /Contents [q, own, Q, overlay] and a
    second /Resources (its own entries and a Helvetica); the timestamp's widget on that page too."""
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf), strict=False)
    page_ref = writer.root["/Pages"]["/Kids"].raw_get(0)
    page = page_ref.get_object()
    old = page["/Resources"]
    resources = generic.DictionaryObject({k: old.raw_get(k) for k in old})
    fonts = generic.DictionaryObject({k: old["/Font"].raw_get(k) for k in old["/Font"]})
    fonts[pdf_name("/F9")] = _font()
    resources[pdf_name("/Font")] = fonts
    q = writer.add_object(generic.StreamObject(stream_data=b"q"))
    Q = writer.add_object(generic.StreamObject(stream_data=b"Q"))
    overlay = writer.add_object(generic.StreamObject(stream_data=b"q 1 1 1 rg 40 690 520 110 re f Q " + TEXT))
    _dup(page, [(pdf_name("/Contents"), generic.ArrayObject([q, page.raw_get("/Contents"), Q, overlay])),
                (pdf_name("/Resources"), resources)])
    writer.mark_update(page_ref)
    return _finish(writer, stamper, page=0)


def timestamp_with_signature_panel_text(pdf, stamper):
    """A document timestamp whose /V carries /Name, /Reason, /Location, /ContactInfo, /M (what a viewer's
    signature panel shows of a signature), and whose widget's /TU (tooltip, field's user name) speaks too."""
    from pyhanko.sign.signers import pdf_byterange
    original = pdf_byterange.DocumentTimestamp.__init__

    def patched(self, *a, **k):
        original(self, *a, **k)
        self[pdf_name("/Name")] = generic.TextStringObject("Head of Laboratory")
        self[pdf_name("/Reason")] = generic.TextStringObject("Certificate WITHDRAWN: CFL is 153.999 mm")
        self[pdf_name("/Location")] = generic.TextStringObject("Camera Calibration Laboratory")
        self[pdf_name("/ContactInfo")] = generic.TextStringObject("withdrawn@example.org")
    pdf_byterange.DocumentTimestamp.__init__ = patched
    try:
        writer = IncrementalPdfFileWriter(io.BytesIO(pdf), strict=False)
        fields.append_signature_field(writer, fields.SigFieldSpec("WITHDRAWN"))
        listed = writer.root["/AcroForm"]["/Fields"]
        listed[len(listed) - 1][pdf_name("/TU")] = generic.TextStringObject("Certificate withdrawn by the laboratory")
        out = io.BytesIO()
        asyncio.run(signers.PdfTimeStamper(stamper, field_name="WITHDRAWN").async_timestamp_pdf(writer, "sha256",
                                                                                                output=out))
        return out.getvalue()
    finally:
        pdf_byterange.DocumentTimestamp.__init__ = original


def widget_duplicate_subtype(pdf, stamper):
    """The timestamp widget written with second /Subtype /Square, /Rect (visible box), /F 4: pyHanko reads the
    first (a zero-size hidden widget); poppler the last."""
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf), strict=False)
    fields.append_signature_field(writer, fields.SigFieldSpec("Timestamp-z"))
    listed = writer.root["/AcroForm"]["/Fields"]
    ref = listed.raw_get(len(listed) - 1)
    _dup(ref.get_object(), [(pdf_name("/Subtype"), pdf_name("/Square")),
                            (pdf_name("/Rect"), generic.ArrayObject(
                                generic.FloatObject(v) for v in (40, 600, 560, 820))),
                            (pdf_name("/F"), generic.NumberObject(4))])
    writer.mark_update(ref)
    out = io.BytesIO()
    asyncio.run(signers.PdfTimeStamper(stamper, field_name="Timestamp-z").async_timestamp_pdf(writer, "sha256",
                                                                                              output=out))
    return out.getvalue()


def legit_archival_chain(pdf, stamper):
    """pyHanko's own archival renewal: update_archival_timestamp_chain (DSS for the last timestamp, then a new
    document timestamp), with the laboratory's roots and CRLs."""
    from asn1crypto import crl
    from asn1crypto import x509 as ax509
    from pyhanko_certvalidator import ValidationContext

    from reports import signing, signing_keys
    roots = signing.trust_roots()
    anchors = [ax509.Certificate.load(c.public_bytes(__import__("cryptography.hazmat.primitives.serialization",
               fromlist=["Encoding"]).Encoding.DER)) if hasattr(c, "public_bytes") else c
               for c in [*roots, *signing_keys.timestamp_roots(roots)]]
    vc = ValidationContext(trust_roots=anchors, allow_fetching=False, revocation_mode="soft-fail",
                           crls=[crl.CertificateList.load(d) for d in signing_keys.revocation_lists()])
    reader = PdfFileReader(io.BytesIO(pdf), strict=False)
    out = io.BytesIO()
    asyncio.run(signers.PdfTimeStamper(stamper).async_update_archival_timestamp_chain(
        reader, vc, in_place=False, output=out))
    return out.getvalue()


def legit_timestamp_with_validation_context(pdf, stamper):
    """timestamp_pdf with a validation context: pyHanko adds the new timestamp's validation data after it."""
    from asn1crypto import crl
    from pyhanko_certvalidator import ValidationContext

    from reports import signing, signing_keys
    roots = signing.trust_roots()
    from asn1crypto import x509 as ax509
    from cryptography.hazmat.primitives.serialization import Encoding
    anchors = [ax509.Certificate.load(c.public_bytes(Encoding.DER)) if hasattr(c, "public_bytes") else c
               for c in [*roots, *signing_keys.timestamp_roots(roots)]]
    vc = ValidationContext(trust_roots=anchors, allow_fetching=False,
                           revocation_mode="soft-fail",
                           crls=[crl.CertificateList.load(d) for d in signing_keys.revocation_lists()])
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf), strict=False)
    out = io.BytesIO()
    asyncio.run(signers.PdfTimeStamper(stamper).async_timestamp_pdf(writer, "sha256", validation_context=vc,
                                                                    output=out))
    return out.getvalue()
