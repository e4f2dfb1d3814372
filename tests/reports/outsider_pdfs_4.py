"""The fourth outside tester's files (#33): where pyHanko's object parser (the app's reader, and the strict
reading of an update's layout) and a viewer's (poppler's) read the same bytes of one object otherwise, and what
the DCC check lets through. Each function ``(pdf_or_xml, stamper) -> bytes`` takes the issued certificate (PDF,
B-LTA, or DCC) and returns new bytes; a PDF ends in a document timestamp of ``stamper`` over the whole file
(``outsider_pdfs_3.restamp``)."""
from pyhanko.pdf_utils import generic

from tests.reports.outsider_pdfs_3 import (
    _reader,
    _with,
    doc_timestamp,
    forged_content,
    page_one,
    restamp,
    serialized,
    stream_body,
    timestamp_revision,
)

# -- 1. a comment inside a hexadecimal string --------------------------------------------------------------
#
# pyHanko reads a hexadecimal string's digits with ``read_non_whitespace``, which skips a comment: in "<% ...
# EOL>", everything from "%" to the end of the line is nothing to it, and the string ends at the next line's ">".
# poppler (and PDF's grammar) has no comment inside a string: the string is "<% >" and ends at the first ">",
# and what follows on the line is read as objects of the dictionary around it.

def _numbers(pdf: bytes) -> dict:
    """The numbers ``timestamp_revision`` gives its objects: widget, value, then the extra ones in order."""
    size = int(_reader(pdf).trailer["/Size"])
    return {"widget": size, "value": size + 1, "first_extra": size + 3}


def hex_comment_page_contents(pdf: bytes, stamper) -> bytes:
    """The document timestamp's revision written by hand (``timestamp_revision``): page 1 written again with its
    /Annots given the timestamp's widget and a second, direct widget dictionary as a document timestamp's (/FT
    /Sig, zero /Rect, /V the timestamp's value, /P a new object: the forged content stream), whose /T is a
    hexadecimal string holding a comment. For pyHanko the comment swallows the rest of its line; for poppler the
    string ends at the first ">", and the line goes on to close the widget and the /Annots array and give the
    page a second /Contents, the forged content stream (the last of a key given twice is poppler's)."""
    numbers = _numbers(pdf)
    content = numbers["first_extra"]

    def for_pyhanko(annots):
        _, page, _ = page_one(pdf)
        body = serialized(_with(page, Annots=generic.ArrayObject()))
        assert body.count(b"/Annots [ ]") == 1, body[-80:]
        items = b" ".join(serialized(item) for item in annots)
        trick = (b"<< /Type /Annot /Subtype /Widget /FT /Sig /F 132 /Rect [0 0 0 0] /P %d 0 R /V %d 0 R "
                 b"/T <" % (content, numbers["value"]) + b"% >>> ] /Contents " + b"%d 0 R /X [ << /Y <\n> >>" % content)
        return body.replace(b"/Annots [ ]", b"/Annots [" + items + b" " + trick + b" ]")

    revision, placed = timestamp_revision(pdf, for_pyhanko, None, {"content": lambda n: stream_body(
        forged_content(pdf))})
    assert placed["content"] == content
    return restamp(revision, stamper)


def hex_comment_widget_appearance(pdf: bytes, stamper) -> bytes:
    """The document timestamp's revision written by hand; its widget's /TU a hexadecimal string holding a comment
    that, for poppler, ends the string and gives the widget a page-sized /Rect, /F 4 (printed, shown) and an
    appearance (/AP /N): a form XObject that paints page 1 white and draws the forged content stream over it.
    pyHanko sees /TU <> and the widget of a document timestamp; the appearance is referred to by its /P."""
    numbers = _numbers(pdf)
    appearance = numbers["first_extra"]
    _, page, content_ref = page_one(pdf)
    box = b" ".join(serialized(v) for v in page["/MediaBox"])
    resources = serialized(page.raw_get("/Resources"))

    def appearance_body(_):
        x0, y0, x1, y1 = (float(v) for v in page["/MediaBox"])
        data = b"q 1 g %.4f %.4f %.4f %.4f re f Q\n" % (x0, y0, x1 - x0, y1 - y0) + forged_content(pdf)
        return stream_body(data, extra=b" /Type /XObject /Subtype /Form /BBox [%s] /Resources %s" % (box, resources))

    revision, placed = timestamp_revision(pdf, None, None, {"appearance": appearance_body})
    assert placed["appearance"] == appearance
    widget = (b"/Rect [0 0 0 0] /P %d 0 R /V %d 0 R >>" % (page_one(pdf)[0].idnum, numbers["value"]))
    assert revision.count(widget) == 1
    tricked = (b"/Rect [0 0 0 0] /P %d 0 R /V %d 0 R /TU <" % (appearance, numbers["value"]) + b"% >" +
               b"/Rect [%s] /F 4 /AP << /N %d 0 R >> /P %d 0 R /Y <\n> >>" % (box, appearance,
                                                                             page_one(pdf)[0].idnum))
    # the revision's offsets move: rebuild it with the widget as written here
    return restamp(_rewritten(pdf, revision, widget, tricked), stamper)


def _rewritten(pdf: bytes, revision: bytes, old: bytes, new: bytes) -> bytes:
    """``revision`` (``pdf`` and one update of plain objects and an xref stream, as ``stream_revision`` writes)
    with ``old`` replaced by ``new`` in its update and the update's xref stream rewritten for the new offsets."""
    import re

    from tests.reports.outsider_pdfs_3 import stream_revision

    base = len(pdf if pdf.endswith(b"\n") else pdf + b"\n")
    update = revision[base:].replace(old, new)
    objects = {int(m[1]): m[2] for m in re.finditer(rb"(\d+) 0 obj\n(.*?)\nendobj\n", update, re.S)}
    xref = max(objects)
    del objects[xref]
    return stream_revision(pdf, objects, {})


# -- 2. a legitimate renewal: pyHanko's own archival timestamp twice ----------------------------------------

def two_pyhanko_document_timestamps(pdf: bytes, stamper) -> bytes:
    """pyHanko's PdfTimeStamper adds a document timestamp to the issued file, then another: nothing but
    document timestamps after the signature, each written by pyHanko."""
    return doc_timestamp(doc_timestamp(pdf, stamper), stamper)


# -- 3. the DCC: white space other than XML's inside the signature -----------------------------------------

def _coded(message: str) -> bytes:
    """``message`` written in four characters XML does not call white space and Python's str.strip() does
    (U+00A0 no-break space, U+2003 em space, U+3000 ideographic space, U+2028 line separator), two bits each."""
    spaces = "\u00a0\u2003\u3000\u2028"
    return "".join(spaces[(b >> s) & 3] for b in message.encode() for s in (6, 4, 2, 0)).encode()


def dcc_unicode_space_in_signature(xml: bytes, stamper) -> bytes:
    """Text between ds:Signature's children (``_coded``: the check strips it with str.strip(), which takes
    those characters for white space; nothing signs it, the enveloped transform removes the signature). The
    XML-DSig schema the check also applies finds character content in an element-only type."""
    return xml.replace(b"<ds:SignatureValue>", _coded("CFL 153.999") + b"<ds:SignatureValue>", 1)


def dcc_unicode_space_in_mixed_content(xml: bytes, stamper) -> bytes:
    """The same coded text where XML-DSig's schema allows character content (ds:Object and ds:Canonicalization
    Method are of mixed types): ds:Object's text before the XAdES properties, and the text of the signature
    timestamp's ds:CanonicalizationMethod (the XAdES schema refuses it between the unsigned properties)."""
    out = xml.replace(b"<ds:Object>", b"<ds:Object>" + _coded("CFL 153.999 mm (withdrawn)"), 1)
    method = b'<ds:CanonicalizationMethod Algorithm="http://www.w3.org/2001/10/xml-exc-c14n#"/>'
    assert out.count(method) == 1
    return out.replace(method, method[:-2] + b">" + _coded("not valid") + b"</ds:CanonicalizationMethod>")


# -- 4. a number pyHanko's reader stops on with an error its callers do not expect --------------------------

def two_dots_in_a_number(pdf: bytes, stamper) -> bytes:
    """The document timestamp's revision written by hand, its widget's /F written "1.3.2": pyHanko reads a
    number with a dot as a decimal.Decimal, which raises decimal.InvalidOperation (an ArithmeticError, not the
    ValueError or PdfReadError the examination takes for an unreadable file) as soon as the form's fields are
    listed; poppler reads "1.3" and goes on (a desktop shows the file as issued)."""
    revision, _ = timestamp_revision(pdf, None, None, {})
    widget = b"/T (Timestamp-3) /F 132 /Rect"
    assert revision.count(widget) == 1
    return restamp(_rewritten(pdf, revision, widget, b"/T (Timestamp-3) /F 1.3.2 /Rect"), stamper)


# -- 5. the DCC: a no-break space inside base64 --------------------------------------------------------------

def dcc_no_break_space_in_timestamp(xml: bytes, stamper) -> bytes:
    """A U+00A0 no-break space in the text of xades:EncapsulatedTimeStamp (not XML white space)."""
    return xml.replace(b"<xades:EncapsulatedTimeStamp>", b"<xades:EncapsulatedTimeStamp>\xc2\xa0", 1)


# -- 6. a dictionary closed by one ">" -------------------------------------------------------------------------
#
# pyHanko ends a dictionary at a ">" and takes the next byte, whatever it is, for the second ">"
# (DictionaryObject.read_from_stream: ``if tok == b">": stream.read(1); break``). poppler reads a lone ">" as an
# error token and goes on looking for the dictionary's keys up to a real ">>", past "endobj", through the next
# object of the file.

def ordered_revision(pdf: bytes, objects: list, size: int | None = None, root_space: bytes = b" ",
                     joint: dict | None = None, xref_joint: bytes = b"\n") -> bytes:
    """``pdf`` with an update of ``objects`` [(number, body)] written in that order (generation 0), then a
    cross-reference stream as pyHanko writes one (/W [1 4 2], /Index ascending; its /Size ``size``, the white
    space of its /Root's reference ``root_space``) and startxref, %%EOF. The white space before an object's
    "N 0 obj" is ``joint.get(N, LF)``, before the cross-reference stream ``xref_joint``."""
    from tests.reports.outsider_pdfs_3 import _id_array, last_startxref

    joint = joint or {}
    reader = _reader(pdf)
    out = bytearray(pdf if pdf.endswith(b"\n") else pdf + b"\n")
    offsets = {}
    for k, (num, body) in enumerate(objects):
        if k:
            out += joint.get(num, b"\n")
        offsets[num] = len(out)
        out += b"%d 0 obj\n" % num + body + b"\nendobj"
    out += xref_joint
    number = max([*offsets, int(reader.trailer["/Size"]) - 1]) + 1
    offsets[number] = len(out)
    index = b" ".join(b"%d 1" % num for num in sorted(offsets))
    data = b"".join(b"\x01" + offsets[num].to_bytes(4, "big") + b"\x00\x00" for num in sorted(offsets))
    root = reader.trailer.raw_get("/Root")
    info = b" /Info %d 0 R" % reader.trailer.raw_get("/Info").idnum if "/Info" in reader.trailer else b""
    head = (b"%d 0 obj\n<< /Type /XRef /Size %d /Root %d" + root_space + b"0" + root_space +
            b"R%s /Prev %d /ID %s /W [1 4 2] /Index [%s] /Length %d >>\nstream\n")
    out += head % (number, size or number + 1, root.idnum, info, last_startxref(pdf), _id_array(reader), index,
                            len(data))
    out += data + b"\nendstream\nendobj\nstartxref\n%d\n%%%%EOF\n" % offsets[number]
    return bytes(out)


def hidden_copies(pdf: bytes, hidden: int | None = None) -> dict:
    """The document timestamp's revision's objects (``_timestamp_objects``) and a data stream numbered
    ``hidden`` (the next free number when None) that the timestamp widget's /P refers to, holding plain copies
    of the file's objects, a trailer and the forged content stream of page 1: what a viewer rebuilding the
    cross-reference by scanning lines finds."""
    from tests.reports.outsider_pdfs_3 import _hidden_in_stream, objstm_copies

    objects, numbers = _timestamp_objects(pdf)
    hidden = numbers["next"] if hidden is None else hidden
    _, _, content = page_one(pdf)
    root = serialized(_reader(pdf).trailer.raw_get("/Root"))
    objects[hidden] = _hidden_in_stream({**objstm_copies(pdf), content.idnum: stream_body(forged_content(pdf))},
                                        root=root)
    widget = numbers["widget"]
    objects[widget] = objects[widget].replace(b"/P %d 0 R" % numbers["page"], b"/P %d 0 R" % hidden)
    return objects


def _timestamp_objects(pdf: bytes) -> tuple[dict, dict]:
    """What a document timestamp's revision writes (``timestamp_revision`` by hand): {number: body} of the form,
    the widget, its value and page 1; and the numbers {widget, value, page, next}."""
    import re

    revision, numbers = timestamp_revision(pdf, None, None, {})
    base = len(pdf if pdf.endswith(b"\n") else pdf + b"\n")
    objects = {int(m[1]): m[2] for m in re.finditer(rb"(\d+) 0 obj\n(.*?)\nendobj\n", revision[base:], re.S)}
    del objects[max(objects)]  # its xref stream
    numbers["page"] = page_one(pdf)[0].idnum
    numbers["next"] = max(objects) + 1
    return objects, numbers


def dictionary_closed_by_one_angle(pdf: bytes, stamper) -> bytes:
    """The document timestamp's revision written by hand, page 1 (its /Annots given the timestamp's widget)
    ending ">" and a line feed instead of ">>"; the object after it a new dictionary << /Contents C 0 R >>, C the
    forged content stream, referred to by the timestamp widget's /P. pyHanko: page 1 as it was, but its widget;
    poppler: page 1 with a second /Contents, the forged one (its dictionary ends at the next object's ">>")."""
    objects, numbers = _timestamp_objects(pdf)
    holder, content = numbers["next"], numbers["next"] + 1
    page = objects.pop(numbers["page"])
    assert page.endswith(b">>")
    widget = numbers["widget"]
    objects[widget] = objects[widget].replace(b"/P %d 0 R" % numbers["page"], b"/P %d 0 R" % holder)
    order = [(numbers["page"], page[:-2] + b">"), (holder, b"<< /Contents %d 0 R >>" % content),
             (content, stream_body(forged_content(pdf))), *sorted(objects.items())]
    return restamp(ordered_revision(pdf, order), stamper)


# -- 7. a /Size poppler cannot hold: it rebuilds the cross-reference by scanning -------------------------------

def huge_xref_size(pdf: bytes, stamper) -> bytes:
    """The document timestamp's revision written by hand, its cross-reference stream's /Size 100000000 (the
    check asks only that it be no less than its objects; pyHanko does not allocate by it). poppler refuses to
    grow its table past INT_MAX / sizeof(XRefEntry) entries, calls the section damaged and rebuilds the
    cross-reference by scanning the file's lines: it then finds, in a data stream the timestamp widget's /P
    refers to (so nothing new is unreferred), plain copies of the file's objects, a trailer, and a later
    "N 0 obj" of page 1's content stream, the forged one."""
    objects = hidden_copies(pdf)
    return restamp(ordered_revision(pdf, sorted(objects.items()), size=100000000), stamper)


# -- 8. a vertical tab: white space to pyHanko's references, not to PDF's (nor poppler's) ------------------------

def vertical_tab_in_root(pdf: bytes, stamper) -> bytes:
    """As ``huge_xref_size`` (a data stream the widget's /P refers to holds plain copies of the file's objects
    and the forged content stream), the cross-reference stream's /Size right, its /Root written "N\\v0\\vR":
    pyHanko reads references with Python's \\s and bytes.isspace(), which take the vertical tab (0x0B) for
    white space, so /Root is the signed catalog's; PDF and poppler do not: /Root is the number N, no catalog,
    and poppler rebuilds the cross-reference by scanning the file's lines."""
    objects = hidden_copies(pdf)
    return restamp(ordered_revision(pdf, sorted(objects.items()), root_space=b"\x0b"), stamper)


# -- 9. validation data in a filter pyHanko does not have -------------------------------------------------------

def _lzw(data: bytes) -> bytes:
    """``data`` LZW-encoded as PDF's /LZWDecode reads it (9-bit codes, each byte a literal, a clear code every
    200 bytes so that the code width never grows), with its end-of-data code."""
    codes = []
    for at in range(0, len(data), 200):
        codes += [256, *data[at:at + 200]]
    codes.append(257)
    bits = "".join(format(code, "09b") for code in codes)
    bits += "0" * (-len(bits) % 8)
    return bytes(int(bits[i:i + 8], 2) for i in range(0, len(bits), 8))


def lzw_crl_in_the_dss(pdf: bytes, stamper) -> bytes:
    """The document timestamp's revision written by hand with the /DSS written again (allowed: it is new since
    the signature), its /CRLs given a second copy of its CRL, as a stream /Filter /LZWDecode (a filter of PDF's
    since 1.0, which every viewer reads). pyHanko's reader raises NotImplementedError for it when the
    examination reads the validation data, which it does not take for an unreadable file: "could not be
    checked" for a file any desktop opens as issued."""
    reader = _reader(pdf)
    dss_ref = reader.root.raw_get("/DSS")
    dss = reader.get_object(dss_ref.reference)
    crl = dss["/CRLs"][0].data
    objects, numbers = _timestamp_objects(pdf)
    copy = numbers["next"]
    crls = generic.ArrayObject([*dss.raw_get("/CRLs"), generic.IndirectObject(copy, 0, None)])
    objects[dss_ref.idnum] = serialized(_with(dss, CRLs=crls))
    encoded = _lzw(crl)
    objects[copy] = b"<< /Length %d /Filter /LZWDecode >>\nstream\n" % len(encoded) + encoded + b"\nendstream"
    return restamp(ordered_revision(pdf, sorted(objects.items())), stamper)


# -- 10. the DCC: the values of the unsigned Id and Target ----------------------------------------------------

def dcc_words_in_the_signature_id(xml: bytes, stamper) -> bytes:
    """ds:Signature's Id (no reference covers it: the enveloped transform removes the element) and, to match,
    the Target of xades:QualifyingProperties and the Id of the signature timestamp, made to read a message of
    the attacker's: signxml writes "SignXMLSignature" and 8 hexadecimal digits, the check takes any value."""
    import re

    old = re.search(rb'<ds:Signature [^>]*Id="([^"]+)"', xml)[1]
    new = b"CFL-153.999-mm-WITHDRAWN-by-the-laboratory"
    out = xml.replace(b'Id="%s"' % old, b'Id="%s"' % new, 1)
    out = out.replace(b'Target="#%s"' % old, b'Target="#%s"' % new, 1)
    return out.replace(b'Id="%s-TimeStamp"' % old, b'Id="%s-TimeStamp"' % new, 1)


# -- 11. the catalog: a comment inside a hexadecimal string in a direct /DSS -----------------------------------

def hex_comment_catalog_pages(pdf: bytes, stamper) -> bytes:
    """The document timestamp's revision written by hand, the catalog written again with its /DSS (the only
    key it may change) a direct dictionary: the /DSS's /Certs and /CRLs as they were, and a key whose value is
    a hexadecimal string holding a comment (see ``hex_comment_page_contents``). For poppler the string ends at
    its first ">", and the line goes on to close the /DSS and give the catalog a second /Pages: a new page tree
    whose first page is page 1 with the forged content stream, the others as they were. The new objects are
    referred to, for pyHanko, from the /DSS."""
    reader = _reader(pdf)
    root_ref = reader.trailer.raw_get("/Root")
    catalog = reader.get_object(root_ref.reference)
    dss = reader.get_object(catalog.raw_get("/DSS").reference)
    pages = catalog["/Pages"]
    page_ref, page, _ = page_one(pdf)
    objects, numbers = _timestamp_objects(pdf)
    tree, new_page, content = numbers["next"], numbers["next"] + 1, numbers["next"] + 2
    others = [*list.__iter__(pages.raw_get("/Kids"))][1:]
    kids = generic.ArrayObject([generic.IndirectObject(new_page, 0, None), *others])
    objects[tree] = serialized(_with(pages, Kids=kids))
    objects[new_page] = serialized(_with(page, Contents=generic.IndirectObject(content, 0, None)))
    objects[content] = stream_body(forged_content(pdf))
    # page 1 as the timestamp's revision writes it keeps the widget: the copy refers to the same /Annots
    direct = serialized(_with(dss, Refs=generic.ArrayObject(
        [generic.IndirectObject(n, 0, None) for n in (tree, new_page)])))
    assert direct.endswith(b">>")
    # pyHanko: /X <> (the comment runs to the line's end), then ">>" ends the /DSS; poppler: /X <%>, ">>" ends
    # the /DSS, /Pages, and /Y << /Z <LF> >> takes up what pyHanko reads after the comment
    trick = direct[:-2] + b" /X <%% >>> /Pages %d 0 R /Y << /Z <\n> >>" % tree
    body = serialized(_with(catalog, DSS=generic.NameObject("/Placeholder")))
    assert body.count(b"/Placeholder") == 1
    objects[root_ref.idnum] = body.replace(b"/Placeholder", trick)
    return restamp(ordered_revision(pdf, sorted(objects.items())), stamper)


# -- 12. a legitimate renewal by pyHanko's own API -------------------------------------------------------------

def pyhanko_archival_chain_update(pdf: bytes, stamper) -> bytes:
    """pyHanko's PdfTimeStamper.update_archival_timestamp_chain: the last document timestamp's validation data
    added to the /DSS (with its /VRI, pyHanko's default) and a new document timestamp, in one update."""
    import asyncio
    import io

    from pyhanko.sign import signers
    from pyhanko_certvalidator import ValidationContext

    from reports import signing, signing_keys

    roots = signing_keys.trust_roots()
    anchors = [signing._asn1(c) for c in {*roots, *signing_keys.timestamp_roots(roots)}]
    context = ValidationContext(trust_roots=anchors, allow_fetching=False, revocation_mode="soft-fail",
                                crls=signing_keys.revocation_lists())
    out = io.BytesIO()
    asyncio.run(signers.PdfTimeStamper(stamper).async_update_archival_timestamp_chain(
        _reader(pdf), context, in_place=False, output=out))
    return out.getvalue()
