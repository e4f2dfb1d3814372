"""What an outside tester made of the issued, B-LTA certificate (#33, session 18): each function returns new
bytes, with a trusted document timestamp of the laboratory's own authority (``stamper``) last, as anyone who
can reach that TSA could make them. Each once read "Signature: intact, trusted" (tests/reports/
test_archive_timestamps.py holds them)."""
import asyncio
import io
import re

from pyhanko.pdf_utils import generic
from pyhanko.pdf_utils.generic import pdf_name, pdf_string
from pyhanko.pdf_utils.incremental_writer import IncrementalPdfFileWriter
from pyhanko.pdf_utils.reader import PdfFileReader
from pyhanko.sign import signers


def doc_timestamp(pdf, stamper, field_name=None):
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf), strict=False)
    out = io.BytesIO()
    asyncio.run(signers.PdfTimeStamper(stamper, field_name=field_name).async_timestamp_pdf(writer, "sha256",
                                                                                            output=out))
    return out.getvalue()


def raw_update(pdf, objects, free=()):
    """A classic incremental update by hand: ``objects`` {(number, generation): body}, ``free`` [(number, gen)]."""
    reader = PdfFileReader(io.BytesIO(pdf), strict=False)
    prev = int(re.findall(rb"startxref\s+(\d+)", pdf)[-1])
    root = reader.trailer.raw_get("/Root")
    out = bytearray(pdf if pdf.endswith(b"\n") else pdf + b"\n")
    offsets = {}
    for (num, gen), body in objects.items():
        offsets[(num, gen)] = len(out)
        out += b"%d %d obj\n" % (num, gen) + body + b"\nendobj\n"
    xref = len(out)
    entries = sorted([(n, b"%010d %05d n \n" % (off, g)) for (n, g), off in offsets.items()]
                     + [(n, b"0000000000 %05d f \n" % g) for n, g in free])
    out += b"xref\n" + b"".join(b"%d 1\n" % n + e for n, e in entries)
    ident = reader.trailer.raw_get("/ID")
    ids = b"/ID [<%s> <%s>]" % (ident[0].original_bytes.hex().encode(), ident[1].original_bytes.hex().encode())
    size = max(int(reader.trailer["/Size"]), max(n for n, _ in entries) + 1)
    out += b"trailer\n<< /Size %d /Root %d %d R /Prev %d %s >>\nstartxref\n%d\n%%%%EOF\n" % (
        size, root.idnum, root.generation, prev, ids, xref)
    return bytes(out)


def _helvetica():
    helvetica = generic.DictionaryObject({pdf_name("/Type"): pdf_name("/Font"), pdf_name("/Subtype"): pdf_name(
        "/Type1"), pdf_name("/BaseFont"): pdf_name("/Helvetica")})
    return generic.DictionaryObject({pdf_name("/Font"): generic.DictionaryObject({pdf_name("/Helv"): helvetica})})


def _nums(*values):
    return generic.ArrayObject(generic.FloatObject(v) for v in values)


def hijack_timestamp_widget(pdf, stamper):
    """Rewrite the issued document timestamp's field/widget (an object introduced after the signature, so never
    compared) into a visible FreeText annotation whose appearance paints over page 1, and hang an empty signature
    field under it (as its kid) for a new document timestamp: neither the page nor the AcroForm changes again."""
    reader = PdfFileReader(io.BytesIO(pdf), strict=False)
    widget = reader.root["/AcroForm"]["/Fields"].raw_get(1).reference  # the issued document timestamp's field
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf), strict=False)
    page = writer.root["/Pages"]["/Kids"].raw_get(0)
    appearance = generic.StreamObject({
        pdf_name("/Type"): pdf_name("/XObject"), pdf_name("/Subtype"): pdf_name("/Form"),
        pdf_name("/BBox"): _nums(0, 0, 500, 120), pdf_name("/Resources"): _helvetica()}, stream_data=(
        b"1 1 1 rg 0 0 500 120 re f 1 0 0 rg BT /Helv 28 Tf 10 60 Td (CERTIFICATE WITHDRAWN) Tj ET "
        b"0 0 0 rg BT /Helv 16 Tf 10 20 Td (CFL = 153.999 mm) Tj ET"))
    ours = generic.IndirectObject(widget.idnum, widget.generation, writer)
    kid = writer.add_object(generic.DictionaryObject({
        pdf_name("/T"): pdf_string("ts"), pdf_name("/FT"): pdf_name("/Sig"), pdf_name("/Type"): pdf_name("/Annot"),
        pdf_name("/Subtype"): pdf_name("/Widget"), pdf_name("/Rect"): _nums(0, 0, 0, 0),
        pdf_name("/F"): generic.NumberObject(2), pdf_name("/P"): page, pdf_name("/Parent"): ours}))
    annotation = ours.get_object()
    annotation.clear()
    annotation.update({
        pdf_name("/Type"): pdf_name("/Annot"), pdf_name("/Subtype"): pdf_name("/FreeText"),
        pdf_name("/Rect"): _nums(50, 700, 550, 820), pdf_name("/F"): generic.NumberObject(4),
        pdf_name("/Contents"): pdf_string("CERTIFICATE WITHDRAWN / CFL = 153.999 mm"),
        pdf_name("/DA"): pdf_string("/Helv 12 Tf 0 g"), pdf_name("/P"): page,
        pdf_name("/AP"): generic.DictionaryObject({pdf_name("/N"): writer.add_object(appearance)}),
        pdf_name("/T"): pdf_string("Timestamps"), pdf_name("/Kids"): generic.ArrayObject([kid])})
    writer.mark_update(ours)
    out = io.BytesIO()
    writer.write(out)
    return doc_timestamp(out.getvalue(), stamper, field_name="Timestamps.ts")


def content_under_new_generation(pdf, stamper):
    """Page 1's content stream (object 6 0) redefined as object 6 *1* in an update: poppler then resolves the page's
    "6 0 R" to nothing (a blank page 1); a reader that ignores generations shows the new text."""
    reader = PdfFileReader(io.BytesIO(pdf), strict=False)
    contents = reader.root["/Pages"]["/Kids"][0].raw_get("/Contents")
    text = b"BT /F1 30 Tf 72 700 Td (REPLACED PAGE) Tj ET"
    body = b"<< /Length %d >>\nstream\n" % len(text) + text + b"\nendstream"
    return doc_timestamp(raw_update(pdf, {(contents.idnum, contents.generation + 1): body}), stamper)


def xmp_rewritten(pdf, stamper):
    """The XMP metadata stream rewritten: another title (a viewer with DisplayDocTitle shows it), PDF/A-1."""
    reader = PdfFileReader(io.BytesIO(pdf), strict=False)
    metadata = reader.root.raw_get("/Metadata")
    data = reader.root["/Metadata"].data
    data = re.sub(rb'(<rdf:li xml:lang="x-default">)[^<]*', rb"\1WITHDRAWN - Report of Calibration CAL-2026-0099",
                  data).replace(b'pdfaid:part="4"', b'pdfaid:part="1"')
    body = b"<< /Type /Metadata /Subtype /XML /Length %d >>\nstream\n" % len(data) + data + b"\nendstream"
    return doc_timestamp(raw_update(pdf, {(metadata.idnum, metadata.generation): body}), stamper)


def info_dictionary(pdf, stamper):
    """A document information dictionary (/Info in the trailer) with another /Title and /Author."""
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf), strict=False)
    writer.trailer[pdf_name("/Info")] = writer.add_object(generic.DictionaryObject({
        pdf_name("/Title"): pdf_string("WITHDRAWN"), pdf_name("/Author"): pdf_string("someone else")}))
    out = io.BytesIO()
    writer.write(out)
    return doc_timestamp(out.getvalue(), stamper)


def freed_with_generation_zero(pdf, stamper):
    """Page 1's content stream freed by an xref entry of generation 0 (what a reader treats as deleted)."""
    reader = PdfFileReader(io.BytesIO(pdf), strict=False)
    contents = reader.root["/Pages"]["/Kids"][0].raw_get("/Contents")
    return doc_timestamp(raw_update(pdf, {}, free=[(contents.idnum, 0)]), stamper)


def redeclared_signature(pdf, stamper):
    """Any change at all (here page 1's calibrated focal length 153.288 painted over with 153.999, and an extra
    text line), then an update that re-declares the laboratory's signature dictionary (an xref entry pointing at
    its original bytes): pyHanko's ``signed_revision`` is the last revision that touched the signature object,
    so the examination compares only what follows that update; a trusted document timestamp last."""
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf), strict=False)
    page = writer.root["/Pages"]["/Kids"][0]
    page_ref = writer.root["/Pages"]["/Kids"].raw_get(0)
    old = page["/Resources"]
    fonts = generic.DictionaryObject({k: old["/Font"].raw_get(k) for k in old["/Font"]}) if "/Font" in old else \
        generic.DictionaryObject()
    fonts[pdf_name("/HelvX")] = generic.DictionaryObject({
        pdf_name("/Type"): pdf_name("/Font"), pdf_name("/Subtype"): pdf_name("/Type1"),
        pdf_name("/BaseFont"): pdf_name("/Helvetica-Bold")})
    resources = generic.DictionaryObject({k: old.raw_get(k) for k in old})
    resources[pdf_name("/Font")] = fonts
    overlay = writer.add_object(generic.StreamObject(stream_data=(
        b"q 1 1 1 rg 318 521 48 13 re f 0 g BT /HelvX 11 Tf 320 524 Td (153.999) Tj ET "
        b"BT /HelvX 9 Tf 52 40 Td (Amended by the laboratory: CFL corrected to 153.999 mm) Tj ET Q")))
    opening = writer.add_object(generic.StreamObject(stream_data=b"q"))
    closing = writer.add_object(generic.StreamObject(stream_data=b"Q"))
    page[pdf_name("/Contents")] = generic.ArrayObject([opening, page.raw_get("/Contents"), closing, overlay])
    page[pdf_name("/Resources")] = resources
    writer.mark_update(page_ref)
    out = io.BytesIO()
    writer.write(out)
    changed = out.getvalue()
    reader = PdfFileReader(io.BytesIO(changed), strict=False)
    signature = reader.root["/AcroForm"]["/Fields"][0].raw_get("/V").reference
    offset = [m.start() for m in re.finditer(rb"(?<![0-9])%d %d obj" % (signature.idnum, signature.generation),
                                             changed)][0]
    prev = int(re.findall(rb"startxref\s+(\d+)", changed)[-1])
    ident = reader.trailer.raw_get("/ID")
    tail = bytearray(changed)
    xref = len(tail)
    tail += b"xref\n%d 1\n%010d %05d n \n" % (signature.idnum, offset, signature.generation)
    tail += b"trailer\n<< /Size %d /Root %d %d R /Prev %d /ID [<%s> <%s>] >>\nstartxref\n%d\n%%%%EOF\n" % (
        int(reader.trailer["/Size"]), reader.trailer.raw_get("/Root").idnum, reader.trailer.raw_get("/Root").generation,
        prev, ident[0].original_bytes.hex().encode(), ident[1].original_bytes.hex().encode(), xref)
    return doc_timestamp(bytes(tail), stamper)


def javascript_on_timestamp_widget(pdf, stamper):
    """A document timestamp whose invisible widget (zero /Rect, /FT /Sig, /V a /DocTimeStamp: all that is
    checked) carries page-open and page-visible JavaScript actions (/AA /PO, /PV), created and filled in the same
    revision."""
    from pyhanko.sign import fields

    writer = IncrementalPdfFileWriter(io.BytesIO(pdf), strict=False)
    fields.append_signature_field(writer, fields.SigFieldSpec("Timestamp-js"))
    listed = writer.root["/AcroForm"]["/Fields"]
    ref = listed.raw_get(len(listed) - 1)
    script = generic.DictionaryObject({pdf_name("/S"): pdf_name("/JavaScript"), pdf_name("/JS"): pdf_string(
        "app.alert('This certificate was WITHDRAWN; the calibrated focal length is 153.999 mm.');")})
    ref.get_object()[pdf_name("/AA")] = generic.DictionaryObject({pdf_name("/PO"): script, pdf_name("/PV"): script})
    writer.mark_update(ref)
    out = io.BytesIO()
    asyncio.run(signers.PdfTimeStamper(stamper, field_name="Timestamp-js").async_timestamp_pdf(writer, "sha256",
                                                                                               output=out))
    return out.getvalue()
