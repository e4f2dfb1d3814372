"""The issued certificate as an archive keeps it and a screen reader reads it (#33, 3): PDF/A-4f and tagged,
with its DCC as the associated file, as it stands signed.

veraPDF cannot be had on this machine (its artifacts are on Maven Central only, which is not reachable), so
these tests read the signed, issued PDF themselves, with pyHanko's reader and poppler, against the clauses of
ISO 19005-4 that the certificate could break: identification, output intent, fonts, forbidden features,
embedded files; and the tags of ISO 32000-2 that a reader of it needs.
"""

import io
import subprocess

import numpy as np
import pytest
from lxml import etree
from PIL import Image
from pyhanko.pdf_utils import generic
from pyhanko.pdf_utils.incremental_writer import IncrementalPdfFileWriter
from pyhanko.pdf_utils.reader import PdfFileReader
from weasyprint import HTML

from reports import pdf as certificate_pdf
from reports.signing import DCC_FILE_NAME
from tests.reports.test_signatures import covered_to_the_end, pyhanko_status

pytestmark = pytest.mark.usefixtures("certificate_world")

RDF = "{http://www.w3.org/1999/02/22-rdf-syntax-ns#}"
PDFAID = "{http://www.aiim.org/pdfa/ns/id/}"
DC = "{http://purl.org/dc/elements/1.1/}"


def reader_of(pdf: bytes) -> PdfFileReader:
    return PdfFileReader(io.BytesIO(pdf))


def value(dictionary, key: str, default=None):
    """A dictionary's entry, the object itself when the entry refers to it."""
    return dictionary[key] if key in dictionary else default


def xmp(reader: PdfFileReader) -> dict:
    """The document's XMP properties by {namespace}name, written as attributes of an rdf:Description or as
    its elements (the text of an element, so dc:title's x-default)."""
    packet = reader.root["/Metadata"]
    assert packet["/Type"] == "/Metadata" and packet["/Subtype"] == "/XML"
    tree = etree.fromstring(packet.data, parser=etree.XMLParser(resolve_entities=False, no_network=True))
    found = {}
    for description in tree.iter(f"{RDF}Description"):
        found |= {name: text for name, text in description.attrib.items() if not name.startswith(RDF)}
        found |= {child.tag: "".join(child.itertext()).strip() for child in description}
    return found


def reachable(reader: PdfFileReader) -> list:
    """Every object of the file's newest revision, reached from its trailer, each once."""
    seen, found, todo = set(), [], [reader.trailer_view]
    while todo:
        item = todo.pop()
        if isinstance(item, generic.IndirectObject):
            if (item.idnum, item.generation) in seen:
                continue
            seen.add((item.idnum, item.generation))
            item = item.get_object()
        if isinstance(item, generic.DictionaryObject):
            found.append(item)
            todo.extend(item.raw_get(key) for key in item if key != "/Prev")
        elif isinstance(item, generic.ArrayObject):
            todo.extend(item)
    return found


def structure(kids) -> list[tuple[str, generic.DictionaryObject]]:
    """The structure elements under ``kids`` (a /K entry of the tag tree), depth first: (type, element)."""
    out, todo = [], [kids]
    while todo:
        kid = todo.pop()
        kid = kid.get_object() if isinstance(kid, generic.IndirectObject) else kid
        if isinstance(kid, generic.ArrayObject):
            todo.extend(reversed(kid))
        elif isinstance(kid, generic.DictionaryObject) and "/S" in kid and value(kid, "/Type", "/StructElem") == \
                "/StructElem":
            out.append((str(kid["/S"]).lstrip("/"), kid))
            if "/K" in kid:
                todo.append(kid.raw_get("/K"))
    return out


def alt_texts(pdf: bytes) -> list[str]:
    """The alternate description of each figure of the tag tree, in order ("" for one without)."""
    elements = structure(reader_of(pdf).root["/StructTreeRoot"].raw_get("/K"))
    return [str(value(element, "/Alt", "")) for kind, element in elements if kind == "Figure"]


FORBIDDEN_ACTIONS = {"/Launch", "/Sound", "/Movie", "/ResetForm", "/ImportData", "/JavaScript", "/Hide",
                     "/SetOCGState", "/Rendition", "/Trans", "/GoTo3DView"}
FONT_FILES = ("/FontFile", "/FontFile2", "/FontFile3")


def forbidden(pdf: bytes) -> list[str]:
    """What ISO 19005-4 forbids, or requires and is missing, among the objects of the file's newest revision:
    encryption, JavaScript and other forbidden actions, trigger events, external or LZW streams, images to
    interpolate or with alternates, transfer functions and halftones, blend spaces that depend on the device,
    fonts not embedded or without a Unicode map, annotations not printed, forms that ask for appearances."""
    reader = reader_of(pdf)
    problems = ["the file is encrypted"] if "/Encrypt" in reader.trailer_view else []
    fonts = 0
    for item in reachable(reader):
        kind = value(item, "/Type")
        for key in ("/JS", "/JavaScript", "/AA", "/OPI", "/Alternates", "/XFA", "/PS"):
            if key in item:
                problems.append(f"{key} in {kind or 'a dictionary'}")
        if value(item, "/S") in FORBIDDEN_ACTIONS:
            problems.append(f"a {item['/S']} action")
        if "/PS" in (value(item, "/Subtype"), value(item, "/Subtype2")):
            problems.append("a PostScript XObject")
        if isinstance(item, generic.StreamObject):
            filters = value(item, "/Filter")
            if "/LZWDecode" in (filters if isinstance(filters, generic.ArrayObject) else [filters]):
                problems.append("an LZW stream")
            if "/F" in item or "/FFilter" in item:
                problems.append("a stream in an external file")
        if value(item, "/Interpolate", False):  # pyHanko's booleans are objects: truth, not identity
            problems.append("an image to interpolate")
        if "/ExtGState" in item:
            for name in item["/ExtGState"]:
                state = item["/ExtGState"][name]
                if "/TR" in state or value(state, "/TR2", "/Default") != "/Default" or "/HTP" in state \
                        or "/HT" in state:
                    problems.append(f"a transfer function or halftone in {state}")
        if kind == "/Group" and value(item, "/S") == "/Transparency" and "/CS" in item:
            space = item["/CS"]
            if not (isinstance(space, generic.ArrayObject) and space[0] == "/ICCBased"):
                problems.append(f"a transparency group blended in {space}")
        if kind == "/Font" and item["/Subtype"] != "/Type3":
            fonts += 1
            described = item["/DescendantFonts"][0] if item["/Subtype"] == "/Type0" else item
            if not any(key in described["/FontDescriptor"] for key in FONT_FILES):
                problems.append(f"the font {item['/BaseFont']} is not embedded")
            if item["/Subtype"] == "/Type0" and "/ToUnicode" not in item:
                problems.append(f"the font {item['/BaseFont']} has no Unicode map")
            if described["/Subtype"] == "/CIDFontType2" and "/CIDToGIDMap" not in described:
                problems.append(f"the font {item['/BaseFont']} has no CIDToGIDMap")
        if kind == "/Annot":
            flags = int(value(item, "/F", 0))
            if not flags & 4 or flags & (1 | 2 | 32 | 256):  # print; not invisible, hidden, (toggle) no view
                problems.append(f"a {item['/Subtype']} annotation that is not printed (flags {flags})")
            x0, y0, x1, y1 = (float(v) for v in item["/Rect"])
            if (x1 - x0 or y1 - y0) and "/N" not in value(item, "/AP", {}):
                problems.append(f"a {item['/Subtype']} annotation without a normal appearance")
        if kind == "/Catalog" and value(value(item, "/AcroForm", {}), "/NeedAppearances", False):
            problems.append("a form that needs appearances")
    if fonts == 0:
        problems.append("no font was found: the file was not read")
    return problems


def test_the_issued_pdf_is_pdf_a_4f_as_signed_over_the_whole_file(issued):
    """ISO 19005-4 6.1.2 and 6.7.3: a PDF 2.0 file that says it is PDF/A-4f (rev 2020) in its XMP; 6.1.3: no
    document information dictionary; 6.2.3: one output intent, GTS_PDFA1, with its sRGB ICC profile. All of it
    in the revision the signature covers, which is the whole file: the signing update kept it."""
    pdf = bytes(issued.pdf)
    assert pdf.startswith(b"%PDF-2.0\n")
    reader = reader_of(pdf)
    facts = xmp(reader)
    assert (facts[f"{PDFAID}part"], facts[f"{PDFAID}rev"], facts[f"{PDFAID}conformance"]) == ("4", "2020", "F")
    assert "/Info" not in reader.trailer_view
    (intent,) = reader.root["/OutputIntents"]
    intent = intent.get_object()
    assert intent["/S"] == "/GTS_PDFA1" and "sRGB" in str(intent["/OutputConditionIdentifier"])
    profile = intent["/DestOutputProfile"]
    icc = profile.data
    # ICC.1 header: its size, a display's profile (class at byte 12), RGB (at 16), the signature (at 36)
    assert int.from_bytes(icc[:4], "big") == len(icc) and icc[36:40] == b"acsp"
    assert (icc[12:16], icc[16:20]) == (b"mntr", b"RGB ")
    assert profile["/N"] == 3
    status = pyhanko_status(pdf)
    assert status.intact and status.valid and covered_to_the_end(pdf, status)
    # WeasyPrint's file, the signature's update, and the revocation data's with the document timestamp (B-LTA)
    assert reader.xrefs.total_revisions == 3


def test_the_issued_pdf_is_tagged_in_its_language_with_its_title_headings_table_headers_and_alt_texts(issued):
    """ISO 32000-2 14.7-14.9, PDF/UA-minded: marked and with a structure tree; its language and title, the
    title shown by the viewer; a heading for the title and each section; every HTML table with its header
    cells as TH; every figure (the plots and the QR code) with an alternate description."""
    reader = reader_of(bytes(issued.pdf))
    root = reader.root
    assert root["/MarkInfo"]["/Marked"]
    assert str(root["/Lang"]) == "en"
    assert root["/ViewerPreferences"]["/DisplayDocTitle"]
    assert xmp(reader)[f"{DC}title"] == f"Report of Calibration {issued.number}"
    elements = structure(root["/StructTreeRoot"].raw_get("/K"))
    kinds = [kind for kind, _ in elements]
    assert kinds[0] == "Document" and kinds.count("H1") == 1 and kinds.count("H2") >= 8
    tables = [element for kind, element in elements if kind == "Table"]
    assert len(tables) >= 5 and kinds.count("TH") >= 20
    for table in tables:  # the facts tables head each row, the figures' tables each column
        cells = [kind for kind, _ in structure(table.raw_get("/K")) if kind in ("TH", "TD")]
        assert "TH" in cells and cells.index("TH") <= 1, cells
    figures = alt_texts(bytes(issued.pdf))
    assert all(figures), figures
    assert [alt.split(":")[0] for alt in figures] == [
        "QR code of the verification address http", "The distortion along each semi-diagonal against the field "
        "angle, with its 95 % interval", "Figure 3, plate 1A", "Figure 5, plate 1A, diameter I-II",
        "Figure 5, plate 1A, diameter III-IV"]
    assert figures[0].endswith(f"/verify/{issued.number}/?key={issued.verification_key}")


def test_the_dcc_is_the_associated_file_of_the_issued_pdf(issued):
    """ISO 19005-4 6.9 and its 4f level: the embedded file's specification has /F and /UF, /Desc and
    /AFRelationship (/Alternative: the certificate for machines), it is in the catalog's /AF, and its stream
    names its MIME type and modification date; the bytes are the DCC as issued (signed)."""
    reader = reader_of(bytes(issued.pdf))
    (spec,) = reader.root["/AF"]
    names = reader.root["/Names"]["/EmbeddedFiles"]["/Names"]
    assert [str(names[0])] == [DCC_FILE_NAME] and names.raw_get(1).idnum == spec.idnum
    spec = spec.get_object()
    assert spec["/Type"] == "/Filespec" and str(spec["/F"]) == str(spec["/UF"]) == DCC_FILE_NAME
    assert spec["/AFRelationship"] == "/Alternative"
    assert f"of {issued.number} revision 0" in str(spec["/Desc"])
    stream = spec["/EF"]["/F"]
    assert stream["/Type"] == "/EmbeddedFile" and stream["/Subtype"] == "/application/xml"
    assert str(stream["/Params"]["/ModDate"]).startswith(issued.issued_at.strftime("D:%Y%m%d%H%M%S"))
    assert stream.data == bytes(issued.dcc) and b"SignatureValue>" in stream.data


def test_the_issued_pdf_holds_nothing_pdf_a_forbids_and_the_check_sees_what_it_would(issued):
    pdf = bytes(issued.pdf)
    assert forbidden(pdf) == []
    # the same check of a copy given JavaScript to run when opened, in an update after the signature's
    writer = IncrementalPdfFileWriter(io.BytesIO(pdf))
    writer.root["/OpenAction"] = writer.add_object(generic.DictionaryObject({
        generic.pdf_name("/S"): generic.pdf_name("/JavaScript"), generic.pdf_name("/JS"): generic.pdf_string("1")}))
    writer.update_root()
    out = io.BytesIO()
    writer.write(out)
    assert forbidden(out.getvalue()) == ["/JS in a dictionary", "a /JavaScript action"]


def pages_drawn(pdf: bytes, folder, name: str) -> list[np.ndarray]:
    path = folder / f"{name}.pdf"
    path.write_bytes(pdf)
    subprocess.run(["pdftoppm", "-r", "72", "-png", str(path), str(folder / name)], check=True)
    return [np.asarray(Image.open(page).convert("RGB")) for page in sorted(folder.glob(f"{name}-*.png"))]


def test_pdf_a_and_tags_change_nothing_drawn(issued, tmp_path):
    """The certificate's HTML typeset as before (neither PDF/A nor tags) and as it is issued: every page draws
    the same pixels."""
    html = certificate_pdf.certificate_html(
        calibration=issued.calibration, number=issued.number, revision=0, issued_at=issued.issued_at,
        signatory=issued.signatory, signatory_role=issued.signatory_role, verification_key=issued.verification_key,
        dcc_sha256=issued.dcc_sha256)
    plain = HTML(string=html, base_url=certificate_pdf.STATIC_PREFIX,
                 url_fetcher=certificate_pdf.StaticOnlyFetcher(fail_on_errors=True)).write_pdf()
    archival = certificate_pdf._pdf(html, variant=certificate_pdf.ISSUED_VARIANT)
    before, after = pages_drawn(plain, tmp_path, "plain"), pages_drawn(archival, tmp_path, "archival")
    assert len(before) == len(after) >= 4
    for number, (was, now) in enumerate(zip(before, after, strict=True), start=1):
        assert was.shape == now.shape and np.array_equal(was, now), f"page {number} differs"
