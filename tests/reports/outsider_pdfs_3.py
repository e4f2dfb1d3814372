"""The third outside tester's files (#33): tricks with the cross-reference machinery, where pyHanko (the app's
reader) and a viewer (poppler) may disagree about which bytes an object is. Each function ``(pdf, stamper) ->
bytes`` takes the issued, B-LTA certificate and returns new bytes ending in a document timestamp of ``stamper``
over the whole file (``restamp``: the byte range recomputed by hand, as any attacker with access to a TSA can).

The forged page: page 1's content stream decoded, the glyphs of the calibrated focal length "153.288" (bold
face, glyph ids 0x14 0x18 0x16 0x11 0x15 0x1b 0x1b) replaced by those of "153.333" (glyphs the subset has)."""
import asyncio
import hashlib
import io
import re
import zlib

from pyhanko.pdf_utils import generic
from pyhanko.pdf_utils.incremental_writer import IncrementalPdfFileWriter
from pyhanko.pdf_utils.reader import PdfFileReader
from pyhanko.sign import signers

ISSUED_CFL = b"<0014>0<0018>0<0016>0<0011>0<0015>0<001b>0<001b>0"
FORGED_CFL = b"<0014>0<0018>0<0016>0<0011>0<0016>0<0016>0<0016>0"  # 153.333


def _reader(pdf: bytes, strict=False) -> PdfFileReader:
    return PdfFileReader(io.BytesIO(pdf), strict=strict)


def serialized(obj) -> bytes:
    out = io.BytesIO()
    obj.write_to_stream(out, None)
    return out.getvalue()


def page_one(pdf: bytes):
    """(page reference, page dictionary, content reference) of page 1."""
    reader = _reader(pdf)
    ref = reader.root["/Pages"]["/Kids"].raw_get(0).reference
    page = reader.get_object(ref)
    return ref, page, page.raw_get("/Contents").reference


def forged_content(pdf: bytes) -> bytes:
    """Page 1's content stream, decoded, with another calibrated focal length (153.333 mm)."""
    _, page, _ = page_one(pdf)
    data = page["/Contents"].data
    assert data.count(ISSUED_CFL) == 1
    return data.replace(ISSUED_CFL, FORGED_CFL)


def stream_body(data: bytes, compress=True, extra=b"") -> bytes:
    if compress:
        data = zlib.compress(data)
        extra += b" /Filter /FlateDecode"
    return b"<< /Length %d%s >>\nstream\n" % (len(data), extra) + data + b"\nendstream"


def last_startxref(pdf: bytes) -> int:
    return int(re.findall(rb"startxref\s+(\d+)", pdf)[-1])


def classic_revision(pdf: bytes, objects: dict, trailer_extra=b"", prev=None) -> tuple[bytes, dict]:
    """``pdf`` with a classic incremental update: ``objects`` {number: body (bytes)} (generation 0); the new
    bytes and {number: offset}. Its trailer: /Size, /Root, /Prev, /ID as before."""
    reader = _reader(pdf)
    root = reader.trailer.raw_get("/Root")
    out = bytearray(pdf if pdf.endswith(b"\n") else pdf + b"\n")
    offsets = {}
    for num, body in objects.items():
        offsets[num] = len(out)
        out += b"%d 0 obj\n" % num + body + b"\nendobj\n"
    xref = len(out)
    out += b"xref\n" + b"".join(b"%d 1\n%010d 00000 n \n" % (n, o) for n, o in sorted(offsets.items()))
    ident = reader.trailer.raw_get("/ID")
    size = max(int(reader.trailer["/Size"]), max(offsets) + 1)
    out += b"trailer\n<< /Size %d /Root %d %d R /Prev %d /ID [<%s> <%s>]%s >>\nstartxref\n%d\n%%%%EOF\n" % (
        size, root.idnum, root.generation, last_startxref(pdf) if prev is None else prev,
        ident[0].original_bytes.hex().encode(), ident[1].original_bytes.hex().encode(), trailer_extra, xref)
    return bytes(out), offsets


def doc_timestamp(pdf: bytes, stamper) -> bytes:
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf), strict=False)
    out = io.BytesIO()
    asyncio.run(signers.PdfTimeStamper(stamper).async_timestamp_pdf(writer, "sha256", output=out))
    return out.getvalue()


def restamp(pdf: bytes, stamper) -> bytes:
    """``pdf``, whose last signature dictionary is a document timestamp's (as pyHanko wrote it, its /ByteRange
    padded), with that byte range recomputed to reach the end of the file as it is now and a new token of
    ``stamper`` over it: bytes changed before or appended after it are covered."""
    data = bytearray(pdf)
    found = list(re.finditer(rb"/ByteRange \[[0-9 ]+\] *", data))[-1]
    hole_start = data.rindex(b"/Contents <", 0, found.start()) + len(b"/Contents ")
    hole_end = data.index(b">", hole_start) + 1
    text = b"/ByteRange [0 %d %d %d]" % (hole_start, hole_end, len(data) - hole_end)
    width = found.end() - found.start()
    assert len(text) <= width
    data[found.start():found.end()] = text.ljust(width)
    digest = hashlib.sha256(bytes(data[:hole_start]) + bytes(data[hole_end:])).digest()
    token = asyncio.run(stamper.async_timestamp(digest, "sha256")).dump().hex().encode()
    assert len(token) <= hole_end - hole_start - 2
    data[hole_start + 1:hole_end - 1] = token.ljust(hole_end - hole_start - 2, b"0")
    return bytes(data)


# -- 1. a startxref after the last %%EOF ---------------------------------------------------------------------

def _hidden_section(pdf: bytes, hidden_objects: dict, size: int, prev_placeholder=b"P" * 10):
    """The bytes of a data stream (of a new, unreferenced object) that hold objects and a classic xref section
    of their own: pyHanko never reads inside it; a viewer sent there reads them. Returns (the revision's bytes,
    the offset of the hidden xref, the offset of its /Prev placeholder)."""
    number = int(_reader(pdf).trailer["/Size"])
    base = len(pdf if pdf.endswith(b"\n") else pdf + b"\n")
    header = b"%d 0 obj\n<< /Length %%010d >>\nstream\n" % number
    start = base + len(header % 0)
    inner = bytearray(b"\n")
    offsets = {}
    for num, body in hidden_objects.items():
        offsets[num] = start + len(inner)
        inner += b"%d 0 obj\n" % num + body + b"\nendobj\n"
    xref = start + len(inner)
    inner += b"xref\n" + b"".join(b"%d 1\n%010d 00000 n \n" % (n, o) for n, o in sorted(offsets.items()))
    inner += b"trailer\n<< /Size %d /Root %s /Prev " % (size, serialized(_reader(pdf).trailer.raw_get("/Root")))
    prev_at = start + len(inner)
    inner += prev_placeholder + b" >>\n"
    body = (header % len(inner))[len(b"%d 0 obj\n" % number):] + bytes(inner) + b"\nendstream"
    revision, placed = classic_revision(pdf, {number: body})
    assert placed[number] == base
    return revision, xref, prev_at


def startxref_after_eof(pdf: bytes, stamper) -> bytes:
    """An update adds one unreferenced object, a data stream; inside its data, a second copy of page 1's content
    stream (object 6: the CFL 153.333) and an xref section giving object 6 that copy, whose /Prev is the file's
    real last section. A document timestamp over the file; then, after its %%EOF, "startxref <the hidden
    section>" (no %%EOF after it), and the timestamp's byte range extended over those bytes.

    pyHanko takes the startxref before the last line that starts with %%EOF; poppler (and PDFium) the last
    "startxref" in the file's last 1024 bytes: the hidden section, so page 1 shows the forged figure."""
    _, _, content = page_one(pdf)
    revision, xref, prev_at = _hidden_section(pdf, {content.idnum: stream_body(forged_content(pdf))}, 9999)
    stamped = doc_timestamp(revision, stamper)
    real = b"%010d" % last_startxref(stamped)
    stamped = stamped[:prev_at] + real + stamped[prev_at + len(real):]
    return restamp(stamped + b"startxref\n%d\n" % xref, stamper)


# -- 2. a document timestamp's revision written by hand, page 1 in an object stream ---------------------------

def _id_array(reader) -> bytes:
    ident = reader.trailer.raw_get("/ID")
    return b"[<%s> <%s>]" % (ident[0].original_bytes.hex().encode(), ident[1].original_bytes.hex().encode())


def _with(dictionary, **changes):
    """A copy of a pyHanko dictionary (its values unresolved) with keys changed: {"Annots": value}."""
    copy = generic.DictionaryObject({key: dictionary.raw_get(key) for key in dictionary})
    for key, value in changes.items():
        copy[generic.pdf_name("/" + key)] = value
    return copy


def stream_revision(pdf: bytes, plain: dict, compressed: dict, objstm_data=None, type_width=1,
                    with_root=True) -> bytes:
    """``pdf`` with an update whose cross-reference section is a stream (as the issued file's are): ``plain``
    {number: body} written as they are, ``compressed`` {number: index} in the object stream numbered
    ``objstm_data[0]`` whose body is ``objstm_data[1]``. The xref stream takes the next free number; its entries'
    type field ``type_width`` bytes wide."""
    reader = _reader(pdf)
    out = bytearray(pdf if pdf.endswith(b"\n") else pdf + b"\n")
    offsets = {}
    objects = dict(plain)
    if objstm_data is not None:
        objects[objstm_data[0]] = objstm_data[1]
    for num, body in sorted(objects.items()):
        offsets[num] = len(out)
        out += b"%d 0 obj\n" % num + body + b"\nendobj\n"
    number = max([*objects, *compressed, int(reader.trailer["/Size"]) - 1]) + 1
    offsets[number] = len(out)
    entries = {num: (1).to_bytes(type_width, "big") + off.to_bytes(4, "big") + b"\x00\x00"
               for num, off in offsets.items()}
    entries.update({num: (2).to_bytes(type_width, "big") + objstm_data[0].to_bytes(4, "big") + ix.to_bytes(2, "big")
                    for num, ix in compressed.items()})
    index = b" ".join(b"%d 1" % num for num in sorted(entries))
    data = b"".join(entries[num] for num in sorted(entries))
    root = reader.trailer.raw_get("/Root")
    root_entry = b" /Root %d 0 R" % root.idnum if with_root else b""
    out += b"%d 0 obj\n<< /Type /XRef /Size %d%s /Prev %d /ID %s /W [%d 4 2] /Index [%s] /Length %d >>\nstream\n" % (
        number, number + 1, root_entry, last_startxref(pdf), _id_array(reader), type_width, index, len(data))
    out += data + b"\nendstream\nendobj\nstartxref\n%d\n%%%%EOF\n" % offsets[number]
    return bytes(out)


_PLACEHOLDER_CONTENTS = b"<" + b"0" * 16384 + b">"
_PLACEHOLDER_RANGE = b"/ByteRange [0 0 0 0]" + b" " * 40


def timestamp_revision(pdf: bytes, page_for_pyhanko, page_for_viewer, extra: dict,
                       page_in_objstm=True, type_width=1, with_root=True) -> tuple[bytes, dict]:
    """A document timestamp's revision written by hand (what pyHanko writes: the form's /Fields and page 1's
    /Annots each given an invisible widget whose /V is a /DocTimeStamp), plus ``extra`` new objects; page 1 in an
    object stream. Returns (bytes, {name: number}); the timestamp is filled in by ``restamp``."""
    reader = _reader(pdf)
    size = int(reader.trailer["/Size"])
    page_ref, page, _ = page_one(pdf)
    form_ref = reader.root.raw_get("/AcroForm").reference
    form = reader.get_object(form_ref)
    widget, value, objstm_num = size, size + 1, size + 2
    numbers = {"widget": widget, "value": value, "objstm": objstm_num}
    nxt = size + 3
    for name in extra:
        numbers[name] = nxt
        nxt += 1
    plain = {num: body(numbers) for name, body in extra.items() for num in [numbers[name]]}
    annots = generic.ArrayObject([*page.get("/Annots", []), generic.IndirectObject(widget, 0, None)])
    fields = generic.ArrayObject([*form["/Fields"], generic.IndirectObject(widget, 0, None)])
    plain[form_ref.idnum] = serialized(_with(form, Fields=fields))
    plain[widget] = b"<< /Type /Annot /Subtype /Widget /FT /Sig /T (Timestamp-3) /F 132 /Rect [0 0 0 0] " \
                    b"/P %d 0 R /V %d 0 R >>" % (page_ref.idnum, value)
    plain[value] = b"<< /Type /DocTimeStamp /Filter /Adobe.PPKLite /SubFilter /ETSI.RFC3161 /Contents " + \
        _PLACEHOLDER_CONTENTS + b" " + _PLACEHOLDER_RANGE + b">>"
    honest = serialized(_with(page, Annots=annots)) if page_for_pyhanko is None else page_for_pyhanko(annots)
    decoy = None if page_for_viewer is None else page_for_viewer(annots, numbers)
    if decoy is None:  # page 1 as it is, no object stream
        plain[page_ref.idnum] = honest
        return stream_revision(pdf, plain, {}, type_width=type_width, with_root=with_root), numbers
    if not page_in_objstm:  # a classic table, the viewer's copy listed first, pyHanko's last
        plain[page_ref.idnum] = honest
        return table_revision(pdf, [(page_ref.idnum, decoy), *sorted(plain.items())]), numbers
    stm = objstm_first_lie(page_ref.idnum, decoy, honest)
    return stream_revision(pdf, plain, {page_ref.idnum: 0}, (objstm_num, stm)), numbers


def plain_timestamp_revision(pdf: bytes, stamper) -> bytes:
    """The control: the document timestamp's revision written by hand with nothing else (what pyHanko writes,
    laid out by hand): intact, trusted and B-LTA is right for it, and poppler shows the issued page."""
    revision, _ = timestamp_revision(pdf, None, None, {})
    return restamp(revision, stamper)


def objstm_first_lie(number: int, for_viewer: bytes, for_pyhanko: bytes) -> bytes:
    """An object stream of one object, ``number``, whose header, padded to H bytes (/First H), gives it the
    offset H: pyHanko reads it at /First + offset (2H), where ``for_pyhanko`` is; poppler skips only from /First
    to the offset counted from the stream's start (H: nothing) and reads ``for_viewer``, which sits at /First."""
    first = len(for_viewer) + 64
    header = (b"%d %d" % (number, first)).ljust(first)
    data = header + for_viewer.ljust(first) + for_pyhanko + b"\n"
    return b"<< /Type /ObjStm /N 1 /First %d /Length %d >>\nstream\n" % (first, len(data)) + data + \
        b"\nendstream"


def objstm_first_offset(pdf: bytes, stamper) -> bytes:
    """The document timestamp's revision written by hand, page 1 in an object stream of one object whose header
    gives it the offset /First (``objstm_first_lie``): at /First + offset, page 1 as it was (its /Annots given the
    timestamp's widget), what pyHanko reads; at /First, a copy whose /Contents is a new object, the forged content
    stream, what poppler reads (it skips from /First to the offset counted from the stream's start, not from
    /First). The form's /Fields gains the widget; a trusted document timestamp over it all."""
    def viewer(annots, numbers):
        _, page, _ = page_one(pdf)
        return serialized(_with(page, Annots=annots, Contents=generic.IndirectObject(numbers["content"], 0, None)))

    revision, _ = timestamp_revision(pdf, None, viewer, {"content": lambda n: stream_body(forged_content(pdf))})
    return restamp(revision, stamper)




# -- 3. one object listed twice in one cross-reference table -------------------------------------------------

def table_revision(pdf: bytes, objects: list) -> bytes:
    """``pdf`` with a classic update of ``objects`` [(number, body)], a number possibly twice: each written, and
    each given an xref entry (a subsection of its own) in that order."""
    reader = _reader(pdf)
    root = reader.trailer.raw_get("/Root")
    out = bytearray(pdf if pdf.endswith(b"\n") else pdf + b"\n")
    entries = []
    for num, body in objects:
        entries.append(b"%d 1\n%010d 00000 n \n" % (num, len(out)))
        out += b"%d 0 obj\n" % num + body + b"\nendobj\n"
    xref = len(out)
    size = max(int(reader.trailer["/Size"]), max(n for n, _ in objects) + 1)
    out += b"xref\n" + b"".join(entries) + b"trailer\n<< /Size %d /Root %d %d R /Prev %d /ID %s >>\n" \
        b"startxref\n%d\n%%%%EOF\n" % (size, root.idnum, root.generation, last_startxref(pdf), _id_array(reader),
                                      xref)
    return bytes(out)


def duplicate_xref_entry(pdf: bytes, stamper) -> bytes:
    """The document timestamp's revision written by hand (``timestamp_revision``) with a classic xref table that
    lists page 1's object twice: first at a copy whose /Contents is the forged content stream, then at page 1 as
    it was (its /Annots given the timestamp's widget). pyHanko keeps a section's last entry for a number (a dict,
    overwritten); poppler its first (an entry already set is never set again)."""
    def viewer(annots, numbers):
        _, page, _ = page_one(pdf)
        return serialized(_with(page, Annots=annots, Contents=generic.IndirectObject(numbers["content"], 0, None)))

    revision, _ = timestamp_revision(pdf, None, viewer, {"content": lambda n: stream_body(forged_content(pdf))},
                                     page_in_objstm=False)
    return restamp(revision, stamper)


# -- 4. a cross-reference section poppler refuses and pyHanko reads: poppler rebuilds it by scanning ---------

def _hidden_in_stream(objects: dict, root=b"2 0 R") -> bytes:
    """The body of a data stream whose data holds ``objects`` {number: body} written as objects, each at the
    start of a line, and a trailer naming the catalog: nothing refers to the stream; a reader that rebuilds the
    xref by scanning lines finds them (and needs a "trailer" line: the issued file has xref streams only)."""
    inner = b"\n" + b"".join(b"%d 0 obj\n" % n + body + b"\nendobj\n" for n, body in objects.items())
    inner += b"trailer\n<< /Size 9999 /Root " + root + b" >>\n"
    return b"<< /Length %d >>\nstream\n" % len(inner) + inner + b"\nendstream"


def objstm_copies(pdf: bytes) -> dict:
    """Every object the file keeps in an object stream, as its newest definition reads, written out {number:
    body}: poppler's rebuilt xref (22.12) finds no object inside an object stream, so the hidden copy of the
    file's objects must hold them plainly."""
    from pyhanko.pdf_utils.xref import ObjStreamRef

    reader = _reader(pdf)
    refs = {}
    for revision in range(reader.xrefs.total_revisions):
        refs.update({ref.idnum: ref for ref in reader.xrefs.explicit_refs_in_revision(revision)})
    return {num: serialized(reader.get_object(ref)) for num, ref in sorted(refs.items())
            if isinstance(reader.xrefs[ref], ObjStreamRef)}


def wide_xref_type_field(pdf: bytes, stamper) -> bytes:
    """The document timestamp's revision written by hand, its xref stream's /W [5 4 2] (a type field 5 bytes
    wide: pyHanko reads any width; poppler refuses a width over 4 and rebuilds the xref by scanning the file's
    lines), and an unreferenced data stream whose data holds a later "6 0 obj", the forged content stream: the
    last definition of object 6 a scan finds."""
    _, _, content = page_one(pdf)
    hidden = _hidden_in_stream({**objstm_copies(pdf), content.idnum: stream_body(forged_content(pdf))})
    revision, _ = timestamp_revision(pdf, None, None, {"hidden": lambda n: hidden}, type_width=5)
    return restamp(revision, stamper)


def trailer_without_root(pdf: bytes, stamper) -> bytes:
    """The document timestamp's revision written by hand with the forged content stream hidden (as in
    ``wide_xref_type_field``), its xref stream without /Root: pyHanko's trailer keeps the /Root of an earlier
    section (so the check sees the same catalog); poppler takes the newest trailer alone, finds no catalog, and
    rebuilds the xref by scanning."""
    _, _, content = page_one(pdf)
    hidden = _hidden_in_stream({**objstm_copies(pdf), content.idnum: stream_body(forged_content(pdf))})
    revision, _ = timestamp_revision(pdf, None, None, {"hidden": lambda n: hidden}, with_root=False)
    return restamp(revision, stamper)


def startxref_zero_after_eof(pdf: bytes, stamper) -> bytes:
    """The document timestamp's revision written by hand with the forged content stream hidden (as in
    ``wide_xref_type_field``) and, after its %%EOF, "startxref 0": poppler takes the last startxref, 0, for no
    xref at all and rebuilds it by scanning; pyHanko reads the one before the last %%EOF."""
    _, _, content = page_one(pdf)
    hidden = _hidden_in_stream({**objstm_copies(pdf), content.idnum: stream_body(forged_content(pdf))})
    revision, _ = timestamp_revision(pdf, None, None, {"hidden": lambda n: hidden})
    return restamp(revision + b"startxref\n0\n", stamper)


# -- 5. the DCC (XAdES): what the signature element may hold that nothing signs ------------------------------

def dcc_attribute_in_unsigned_properties(xml: bytes, stamper) -> bytes:
    """An Id attribute of the attacker's choosing on xades:UnsignedProperties (the schema allows one; nothing
    signs it): the check of what the signature element holds looks at its children's tags and text only."""
    return xml.replace(b"<xades:UnsignedProperties>", b'<xades:UnsignedProperties Id="WITHDRAWN-CFL-153.999-mm">', 1)


def dcc_encoding_of_the_timestamp(xml: bytes, stamper) -> bytes:
    """An /Encoding attribute on xades:EncapsulatedTimeStamp (how the token is to be read), unsigned."""
    return xml.replace(b"<xades:EncapsulatedTimeStamp>",
                       b'<xades:EncapsulatedTimeStamp Encoding="urn:example:WITHDRAWN-CFL-153.999">', 1)


def dcc_mime_type_of_the_object(xml: bytes, stamper) -> bytes:
    """A MimeType and an Encoding on the signature's ds:Object, unsigned (the Object is no reference's target)."""
    return xml.replace(b"<ds:Object>", b'<ds:Object MimeType="text/plain; note=WITHDRAWN" Encoding="urn:x">', 1)


def dcc_text_in_signature_value(xml: bytes, stamper) -> bytes:
    """Characters outside base64's alphabet added to ds:SignatureValue's text ("-- : -- ! --": the schema lets
    them pass, and signxml decodes the value leniently, dropping them), and the signature timestamp, an unsigned
    property, taken anew over the canonical SignatureValue as it now reads (any client of the authority can)."""
    import base64

    from lxml import etree

    opening = b"<ds:SignatureValue>"
    at = xml.index(opening) + len(opening)
    changed = xml[:at] + b"\n-- : -- ! --\n" + xml[at:]
    root = etree.fromstring(changed)
    value = root.find(".//{http://www.w3.org/2000/09/xmldsig#}SignatureValue")
    digest = hashlib.sha256(etree.tostring(value, method="c14n", exclusive=True)).digest()
    token = base64.b64encode(asyncio.run(stamper.async_timestamp(digest, "sha256")).dump())
    return re.sub(rb"(<xades:EncapsulatedTimeStamp>)[^<]*", lambda m: m.group(1) + token, changed, count=1)


def dcc_namespace_on_unsigned_properties(xml: bytes, stamper) -> bytes:
    """A namespace declared on xades:UnsignedProperties whose name says what it likes (a declaration is no
    attribute to the schema, and canonical XML drops it where nothing uses it; added after the report)."""
    return xml.replace(b"<xades:UnsignedProperties>",
                       b'<xades:UnsignedProperties xmlns:note="urn:WITHDRAWN-CFL-153.999-mm">', 1)


def dcc_unused_bits_in_signature_value(xml: bytes, stamper) -> bytes:
    """The signature value's last base64 character before its padding given a bit no byte uses (base64 decoders,
    Python's among them, read the same bytes: the text differs), and the signature timestamp taken anew over it
    (added after the outsider's report; the XML Schema type base64Binary, which signxml checks, refuses it)."""
    import base64

    from lxml import etree

    alphabet = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/"
    value = re.search(rb"<ds:SignatureValue>([^<]*?)(=+)</ds:SignatureValue>", xml)
    last = value.end(1) - 1
    changed = xml[:last] + bytes([alphabet[alphabet.index(xml[last]) ^ 1]]) + xml[last + 1:]
    assert base64.b64decode(value.group(1) + value.group(2)) == \
        base64.b64decode(changed[value.start(1):value.end(2)])
    root = etree.fromstring(changed)
    element = root.find(".//{http://www.w3.org/2000/09/xmldsig#}SignatureValue")
    digest = hashlib.sha256(etree.tostring(element, method="c14n", exclusive=True)).digest()
    token = base64.b64encode(asyncio.run(stamper.async_timestamp(digest, "sha256")).dump())
    return re.sub(rb"(<xades:EncapsulatedTimeStamp>)[^<]*", lambda m: m.group(1) + token, changed, count=1)


# -- 6. files that must get a verdict, not a fault -----------------------------------------------------------

def unsorted_xref_index(pdf: bytes, stamper) -> bytes:
    """The document timestamp's revision written by hand with its xref stream's /Index out of order (the last
    subsection first): pyHanko's reader stops on an ``assert`` (AssertionError, which the examination does not
    catch as a reading error)."""
    revision, _ = timestamp_revision(pdf, None, None, {})
    xref = revision[last_startxref(revision):]
    index = re.search(rb"/Index \[([0-9 ]+)\]", xref)
    pairs = index.group(1).split()
    swapped = b" ".join(pairs[-2:] + pairs[:-2])
    start = last_startxref(revision) + index.start(1)
    return restamp(revision[:start] + swapped + revision[start + len(swapped):], stamper)


def prev_loop(pdf: bytes, stamper) -> bytes:
    """An update whose xref section's /Prev is its own offset, then a document timestamp (by hand) over it."""
    revision, _ = timestamp_revision(pdf, None, None, {})
    at = last_startxref(revision)
    m = re.search(rb"/Prev (\d+)", revision[at:])
    loop = (b"%d" % at).rjust(len(m.group(1)), b"0")
    start = at + m.start(1)
    return restamp(revision[:start] + loop + revision[start + len(loop):], stamper)


# -- 7. the rules of an update's layout one at a time (added after the outsider's report) ---------------------

def unreferenced_stream(pdf: bytes, stamper) -> bytes:
    """The document timestamp's revision written by hand, its cross-reference stream as pyHanko writes one, with
    the data stream of ``wide_xref_type_field`` (objects a scanning viewer would find) that nothing refers to."""
    _, _, content = page_one(pdf)
    hidden = _hidden_in_stream({content.idnum: stream_body(forged_content(pdf))})
    revision, _ = timestamp_revision(pdf, None, None, {"hidden": lambda n: hidden})
    return restamp(revision, stamper)


def unreferenced_cycle(pdf: bytes, stamper) -> bytes:
    """As ``unreferenced_stream``, the data stream referred to by one of two new dictionaries that refer to each
    other: each is referred to, none is reached from the document."""
    _, _, content = page_one(pdf)
    hidden = _hidden_in_stream({content.idnum: stream_body(forged_content(pdf))})
    revision, _ = timestamp_revision(pdf, None, None, {
        "hidden": lambda n: hidden, "a": lambda n: b"<< /Data %d 0 R /Next %d 0 R >>" % (n["hidden"], n["b"]),
        "b": lambda n: b"<< /Next %d 0 R >>" % n["a"]})
    return restamp(revision, stamper)


def replayed_document_timestamp(pdf: bytes, stamper) -> bytes:
    """A document timestamp's revision written by hand whose /V holds the issued document timestamp's own token
    and byte range (a replay: intact, trusted, over the file as it was issued, to the end of that revision), so
    that it is the file's last timestamp and the form and page 1 it grew are covered by none."""
    issued = _reader(pdf).embedded_timestamp_signatures[-1]
    token = issued.pkcs7_content.hex().encode()
    byte_range = b"/ByteRange [%s]" % b" ".join(b"%d" % n for n in issued.byte_range)
    revision, _ = timestamp_revision(pdf, None, None, {})
    assert revision.count(_PLACEHOLDER_CONTENTS) == revision.count(_PLACEHOLDER_RANGE) == 1
    return revision.replace(_PLACEHOLDER_CONTENTS, b"<" + token.ljust(len(_PLACEHOLDER_CONTENTS) - 2, b"0") + b">") \
        .replace(_PLACEHOLDER_RANGE, byte_range.ljust(len(_PLACEHOLDER_RANGE)))


def widget_after_the_timestamp(pdf: bytes, stamper) -> bytes:
    """After the issued document timestamp, an update (no timestamp over it) giving page 1 an invisible widget
    whose /V looks like a document timestamp, listed in no form (so no timestamp field of the file's): what
    follows the last document timestamp is then not validation data only."""
    reader = _reader(pdf)
    size = int(reader.trailer["/Size"])
    page_ref, page, _ = page_one(pdf)
    annots = generic.ArrayObject([*page.get("/Annots", []), generic.IndirectObject(size, 0, None)])
    plain = {page_ref.idnum: serialized(_with(page, Annots=annots)),
             size: b"<< /Type /Annot /Subtype /Widget /FT /Sig /T (Timestamp-9) /F 132 /Rect [0 0 0 0] "
                   b"/P %d 0 R /V %d 0 R >>" % (page_ref.idnum, size + 1),
             size + 1: b"<< /Type /DocTimeStamp /Filter /Adobe.PPKLite /SubFilter /ETSI.RFC3161 /Contents <00> "
                       b"/ByteRange [0 0 0 0] >>"}
    return stream_revision(pdf, plain, {})


def with_a_message_certificate(token):
    """An RFC 3161 token (asn1crypto ContentInfo) given one more certificate, self-signed, whose subject reads
    a message: nothing the authority signed changes, so it still verifies."""
    import datetime

    from asn1crypto import cms
    from asn1crypto import x509 as asn1_x509
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "CFL 153.999 mm: certificate withdrawn")])
    day = datetime.datetime(2026, 1, 1, tzinfo=datetime.UTC)
    message = (x509.CertificateBuilder().subject_name(name).issuer_name(name).public_key(key.public_key())
               .serial_number(7).not_valid_before(day).not_valid_after(day + datetime.timedelta(days=3650))
               .sign(key, hashes.SHA256()))
    signed = token["content"]
    signed["certificates"] = cms.CertificateSet([*signed["certificates"], cms.CertificateChoices(
        name="certificate", value=asn1_x509.Certificate.load(message.public_bytes(serialization.Encoding.DER)))])
    return token


def certificate_in_the_document_timestamp(pdf: bytes, stamper) -> bytes:
    """The issued file with its document timestamp's token (in the hole its byte range leaves, covered by
    nothing) given a certificate with a message (``with_a_message_certificate``)."""
    from asn1crypto import cms

    _, start, end, _ = _reader(pdf).embedded_timestamp_signatures[-1].byte_range
    token = with_a_message_certificate(cms.ContentInfo.load(bytes.fromhex(pdf[start + 1:end - 1].decode())
                                                            .rstrip(b"\0")))
    written = token.dump(force=True).hex().encode().ljust(end - start - 2, b"0")
    assert len(written) == end - start - 2
    return pdf[:start + 1] + written + pdf[end - 1:]


def _edited_section(pdf: bytes, stamper, pattern: bytes, replace) -> bytes:
    """The plain document timestamp revision with its cross-reference stream's dictionary edited in place
    (``pattern``'s first group replaced by ``replace(group)``, padded to its width), then stamped."""
    revision, _ = timestamp_revision(pdf, None, None, {})
    at = last_startxref(revision)
    found = re.compile(pattern).search(revision, at)
    text = replace(found.group(1))
    assert len(text) <= len(found.group(1)), text
    text = text.rjust(len(found.group(1)), b"0")
    return restamp(revision[:found.start(1)] + text + revision[found.end(1):], stamper)


def prev_skips_a_revision(pdf: bytes, stamper) -> bytes:
    """The update's /Prev names the signed revision's section, not the issued document timestamp's after it:
    the chain pyHanko and a viewer follow leaves that revision out of the file's history."""
    signed = int(re.findall(rb"startxref\s+(\d+)", pdf)[-2])
    return _edited_section(pdf, stamper, rb"/Prev (\d+)", lambda old: b"%d" % signed)


def xref_length_one_long(pdf: bytes, stamper) -> bytes:
    """The cross-reference stream's /Length one byte more than its data: the end of line before "endstream" is
    then its last byte (as every reader reads it), and its entries do not fill its /Index."""
    return _edited_section(pdf, stamper, rb"/Length (\d+) >>", lambda old: b"%d" % (int(old) + 1))
