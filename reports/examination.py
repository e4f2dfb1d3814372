"""What a PDF or DCC file says of its signature, checked offline against given trust roots.

No Django and no database here: ``examine_file`` runs in a confined child process (common/confined.py,
called by ``reports.signing.examine``), since what it reads is a visitor's upload.

- A PDF: its last regular signature (the laboratory's) must cover the entire file, or be followed only by
  validation data (a /DSS) and document timestamps, the last of which covers the entire file (PAdES-B-LTA).
  That is read from the /ByteRange against the file's length, and what follows the signature is checked
  object by object (``_added_after``) and byte by byte (``_tail_layout``: laid out as pyHanko writes an update,
  since other readers take any other layout otherwise): pyHanko's difference analysis, which a file can make
  cost 2^N (issue #29), is never run. A signature with an RFC 3161 timestamp that is intact and
  chains to the timestamp roots is judged at the time the timestamp proves, with the file's revocation data
  and the laboratory's CRLs: signed before its signer's certificate expired or was revoked, it stays
  trusted after. Without one, it is judged at the moment of checking (``at``, else now).
- A DCC: exactly one XML signature, the last child of the root, holding SignedInfo, SignatureValue, KeyInfo
  and, for XAdES, one ds:Object of its properties (signed, and a signature timestamp), over the whole
  document; no comments, processing instructions, DTD or entity anywhere; on what no digest covers, no
  attribute or namespace beyond signxml's, and base64 text that is base64 only. Canonicalisation drops comments
  and the enveloped transform drops the signature element, so text there would read as signed while it is
  not.
"""

import base64
import dataclasses
import datetime
import hashlib
import io
import os
import re
import tempfile
import warnings
import zlib
from dataclasses import dataclass, field

warnings.filterwarnings("ignore", message="DSA is deprecated", module="pyhanko")

# What the confined child imports before its limits (common/confined.py): the libraries every check uses
PRELOAD = ("lxml.etree", "cryptography.x509", "asn1crypto.cms", "pyhanko.pdf_utils.reader", "pyhanko.sign.validation",
           "pyhanko.sign.validation.dss", "pyhanko.sign.validation.generic_cms", "pyhanko_certvalidator", "signxml",
           "signxml.xades")

DS = "{http://www.w3.org/2000/09/xmldsig#}"
XADES = "{http://uri.etsi.org/01903/v1.3.2#}"
DCC_NS = "{https://ptb.de/dcc}"
_SIGNATURE_CHILDREN = {f"{DS}SignedInfo", f"{DS}SignatureValue", f"{DS}KeyInfo"}
_EXCLUSIVE_C14N = "http://www.w3.org/2001/10/xml-exc-c14n#"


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
    timestamped_at: datetime.datetime | None = None  # what an intact, trusted timestamp proves (PAdES-B-T)
    timestamped_by: str = ""
    archived_at: datetime.datetime | None = None  # what a document timestamp over the whole file proves (B-LTA)
    level: str = ""  # the PAdES baseline level the PDF's signature reaches, as checked ("B-B" … "B-LTA")
    revoked: bool = False  # untrusted because a certificate of the signer's chain was revoked before it was judged
    signer_out_of_date: bool = False  # untrusted because the signer's certificate was not valid when judged
    number: str = ""  # the certificate the DCC names (a PDF is matched by its bytes)
    revision: int | None = None
    unchecked: str = ""  # why the file could not be checked (its check ran out of time or memory)
    problems: list[str] = field(default_factory=list)

    @property
    def genuine_signature(self) -> bool:
        return self.signed and self.intact and self.trusted and not self.unchecked

    _TIMES = ("signed_at", "timestamped_at", "archived_at")

    def to_dict(self) -> dict:
        values = dataclasses.asdict(self)
        for name in self._TIMES:
            moment = getattr(self, name)
            values[name] = moment.isoformat() if isinstance(moment, datetime.datetime) else None
        return values

    @classmethod
    def from_dict(cls, values: dict) -> "Examination":
        names = {f.name for f in dataclasses.fields(cls)}
        found = cls(**{name: value for name, value in values.items() if name in names})
        for name in cls._TIMES:
            try:
                moment = datetime.datetime.fromisoformat(getattr(found, name)) if getattr(found, name) else None
            except (TypeError, ValueError):
                moment = None
            setattr(found, name, moment)
        return found


def kind_of(data: bytes) -> str:
    head = data[:1024].removeprefix(b"\xef\xbb\xbf").lstrip()  # an editor may have saved it with a BOM
    if head.startswith(b"%PDF"):
        return "pdf"
    if head.startswith(b"<") and b"digitalCalibrationCertificate" in data[:4096]:
        return "dcc"
    return ""


def examine_file(data: bytes, roots: list[str], timestamp_roots: list[str] | None = None, at: str = "",
                 crls: list[str] = ()) -> dict:
    """Check a PDF or DCC file against the trust roots (PEM; ``timestamp_roots`` for a PDF's timestamps,
    default ``roots``) and the laboratory's CRLs (base64 DER) besides those the file holds, at the moment
    ``at`` (ISO 8601; default now); its Examination as a dict. Never raises on what a visitor uploads."""
    found = Examination(sha256=hashlib.sha256(data).hexdigest(), kind=kind_of(data))
    if found.kind == "pdf":
        _examine_pdf(data, roots, found, roots if timestamp_roots is None else timestamp_roots,
                     datetime.datetime.fromisoformat(at) if at else None, [base64.b64decode(c) for c in crls])
    elif found.kind == "dcc":
        _examine_dcc(data, roots, found, roots if timestamp_roots is None else timestamp_roots,
                     datetime.datetime.fromisoformat(at) if at else None, [base64.b64decode(c) for c in crls])
    else:
        found.problems.append("the file is neither a PDF nor a Digital Calibration Certificate (XML)")
    return found.to_dict()


_NOT_WHOLE = "the signature does not cover the whole file: something was added after signing"


def _last_byte_range(data: bytes) -> list[int] | None:
    """The /ByteRange nearest the end of the file, as written (None when there is none)."""
    found = list(re.finditer(rb"/ByteRange\s*\[\s*(\d+)\s+(\d+)\s+(\d+)\s+(\d+)\s*\]", data))
    return [int(n) for n in found[-1].groups()] if found else None


def _certificates(pems: list[str]) -> list:
    from asn1crypto import pem, x509

    return [x509.Certificate.load(pem.unarmor(text.encode())[2]) for text in pems]


def _examine_pdf(data: bytes, roots: list[str], found: Examination, timestamp_roots: list[str],
                 at: datetime.datetime | None, crls: list[bytes]) -> None:
    from pyhanko.pdf_utils.reader import PdfFileReader
    from pyhanko.sign.validation import validate_pdf_signature, validate_pdf_timestamp
    from pyhanko.sign.validation.status import SignatureCoverageLevel

    byte_range = _last_byte_range(data)
    try:
        reader = PdfFileReader(io.BytesIO(data), strict=False)
        signatures, archives = reader.embedded_regular_signatures, reader.embedded_timestamp_signatures
        store = _validation_data(reader)
    except Exception as error:  # noqa: BLE001 - a visitor's file: whatever stops pyHanko reading it (an assert on
        # a cross-reference section, a number with two points, a filter it lacks) is a verdict, not a fault
        reason = "a number that is not one" if isinstance(error, ArithmeticError) else error or type(error).__name__
        found.problems.append(f"the PDF cannot be read ({reason})")
        return
    if not signatures:
        found.problems.append("the PDF carries no digital signature")
        return
    found.signed = True
    last = signatures[-1]

    def to_the_end(signature) -> bool:
        return (byte_range is not None and byte_range[2] + byte_range[3] == len(data)
                and list(signature.byte_range) == byte_range)

    trust, stamps = _certificates(roots), _certificates(timestamp_roots)

    def context(anchors, moment, retroactive=False):
        # what the file's /DSS holds and the laboratory's own CRLs; a certificate that names where its status is
        # said must have it; judged at an earlier moment, a CRL issued since still says what was revoked before
        return store(trust_roots=anchors, allow_fetching=False, moment=moment, crls=crls,
                     revocation_mode="hard-fail", retroactive_revinfo=retroactive)

    def validated(moment, retroactive=False):
        return validate_pdf_signature(last, context(trust, moment, retroactive), skip_diff=True,
                                      ts_validation_context=context(stamps, at))

    try:
        ends_at_end = to_the_end(last)
        archive = archives[-1] if archives else None
        signed = _revision_ending_at(reader, sum(list(last.byte_range)[2:]))
        stamped = _revision_ending_at(reader, sum(list(archive.byte_range)[2:])) if archive is not None else None
        if not ends_at_end and signed is not None and stamped is not None and stamped > signed:
            added = _added_after(reader, signed) or _tail_layout(data, sum(list(last.byte_range)[2:]), reader, signed)
            if added:
                found.problems += [_NOT_WHOLE, f"after the signature the file was given {added}"]
            else:
                try:
                    stamp = validate_pdf_timestamp(archive, context(stamps, at), skip_diff=True)
                except Exception:  # noqa: BLE001 - its token unreadable: it vouches for nothing
                    stamp = None
                if extra := _token_extras(archive.pkcs7_content):  # the one token nothing covers
                    found.problems.append(f"the document timestamp holds {extra}")
                    stamp = None
                # to the end, or to the end of a revision after which only validation data was added (pyHanko's
                # update_archival_timestamp_chain adds the new timestamp's /VRI after it)
                if stamp is not None and stamp.intact and stamp.valid and stamp.trusted and (
                        stamp.coverage == SignatureCoverageLevel.ENTIRE_FILE
                        or stamp.coverage == SignatureCoverageLevel.ENTIRE_REVISION
                        and _validation_only_after(reader, stamped)):
                    found.archived_at = stamp.timestamp.astimezone(datetime.UTC)
                    ends_at_end = True
                else:
                    found.problems.append("the document timestamp over the file is not intact or not from a "
                                          "trusted timestamp authority")
        elif not ends_at_end:
            found.problems.append(_NOT_WHOLE)
        status = validated(at)
        stamp = status.timestamp_validity
        if stamp is not None and stamp.intact and stamp.valid and stamp.trusted:
            found.timestamped_at = stamp.timestamp.astimezone(datetime.UTC)
            found.timestamped_by = _signer_name(*(stamp.signing_cert.subject.native.get(name, "")
                                                  for name in ("common_name", "organization_name")))
            status = validated(stamp.timestamp, retroactive=True)  # the signer's certificate as it was then
        elif stamp is not None:
            found.problems.append("the signature's timestamp is not intact or not from a trusted timestamp "
                                  "authority: the signature is judged at the time of checking")
    except Exception as error:  # noqa: BLE001 - a visitor's file: any failure of the validator is a verdict
        found.problems.append(f"the signature cannot be checked ({type(error).__name__}: {error})")
        return
    entire = ends_at_end and (status.coverage == SignatureCoverageLevel.ENTIRE_FILE or found.archived_at)
    found.intact = bool(status.intact and status.valid and entire)
    found.trusted = bool(status.trusted)
    found.level = _level(found, bool(store.keywords))
    if status.signing_cert:
        names = status.signing_cert.subject.native
        found.signer = _signer_name(names.get("common_name", ""), names.get("organization_name", ""))
    # a signing time a datetime can hold (asn1crypto reads the year 0 as its own extended_datetime)
    reported = status.signer_reported_dt
    if isinstance(reported, datetime.datetime) and datetime.MINYEAR < reported.year < datetime.MAXYEAR:
        found.signed_at = reported
    elif reported is not None:
        found.problems.append("the signature states a signing time no calendar holds")
    if not (status.intact and status.valid):
        found.problems.append("the PDF was changed after it was signed: its signature no longer matches its bytes")
    elif ends_at_end and not entire:
        found.problems.append(_NOT_WHOLE)
    if not status.trusted:
        unknown = not status.revoked and _trusted_without_revocation(last, trust, found.timestamped_at or at)
        found.problems.append(_untrusted(status, found, at, revocation_unknown=unknown))


def _trusted_without_revocation(signature, trust: list, moment: datetime.datetime | None) -> bool:
    """Whether the signer would be trusted if its revocation status were not asked for (why it is not, then)."""
    from pyhanko.sign.validation import validate_pdf_signature
    from pyhanko_certvalidator import ValidationContext

    lenient = ValidationContext(trust_roots=trust, moment=moment, allow_fetching=False, revocation_mode="soft-fail")
    return bool(validate_pdf_signature(signature, lenient, skip_diff=True).trusted)


def _untrusted(status, found: Examination, at: datetime.datetime | None, revocation_unknown: bool) -> str:
    """Why a PDF's signer is not trusted, as a person reads it."""
    judged = found.timestamped_at or at
    if status.revoked:
        revoked = status.revocation_details
        which = "a certificate above the signer's" if revoked.ca_revoked else "the signer's certificate"
        found.revoked = True
        return (f"{which} was revoked on {revoked.revocation_date:%Y-%m-%d %H:%M} UTC "
                f"({revoked.revocation_reason.human_friendly}), before the moment the signature is judged at "
                f"({judged or datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC)")
    reason = "the signer's certificate does not chain to the laboratory's root"
    if status.signing_cert is not None:
        validity = status.signing_cert["tbs_certificate"]["validity"]
        reason = _out_of_date(validity["not_before"].native, validity["not_after"].native, judged, found,
                              "no trusted timestamp proves the signature older") or reason
    if revocation_unknown and not found.signer_out_of_date:
        reason = ("the revocation status of the signer's certificate is not known for the moment it is judged "
                  "(no CRL or OCSP answer in the file or in the laboratory's SIGNING_CRL_FILE covers it)")
    return reason


def _level(found: Examination, has_revocation_data: bool) -> str:
    """The PAdES baseline level a signature reaches, as checked: B-B, and B-T with a trusted timestamp, B-LT
    with the chain's revocation data in the file, B-LTA with a document timestamp over it."""
    if found.timestamped_at is None:
        return "B-B"
    if not has_revocation_data:
        return "B-T"
    return "B-LTA" if found.archived_at is not None else "B-LT"


_DSS_ENTRIES = 1000  # a signer's chain and a timestamp authority's, with their CRLs, are a dozen


def _validation_data(reader):
    """A maker of validation contexts that adds what the file's /DSS holds (certificates, CRLs, OCSP answers):
    ``store(**kwargs)``; ``store.keywords`` is empty when the file has no /DSS."""
    import functools

    from asn1crypto import crl, ocsp
    from pyhanko.sign.validation.dss import DocumentSecurityStore, NoDSSFoundError
    from pyhanko_certvalidator import ValidationContext

    stored = reader.root["/DSS"] if "/DSS" in reader.root else None  # [] resolves a reference, get() does not
    listed = sum(len(stored[key]) for key in ("/Certs", "/OCSPs", "/CRLs")
                 if isinstance(stored, dict) and key in stored and isinstance(stored[key], list))
    if listed > _DSS_ENTRIES:  # each is parsed: one CRL listed 100,000 times took the check past its limits
        raise ValueError(f"a /DSS of {listed} certificates, CRLs and OCSP answers, more than {_DSS_ENTRIES}")
    try:
        dss = DocumentSecurityStore.read_dss(reader)
    except NoDSSFoundError:
        return functools.partial(ValidationContext)
    revocation = {"other_certs": list(dss.load_certs()),
                  "ocsps": [ocsp.OCSPResponse.load(ref.get_object().data) for ref in dss.ocsps],
                  "crls": [crl.CertificateList.load(ref.get_object().data) for ref in dss.crls]}
    if not any(revocation.values()):
        return functools.partial(ValidationContext)

    def store(crls=(), **kwargs):
        return ValidationContext(other_certs=revocation["other_certs"], ocsps=revocation["ocsps"],
                                 crls=[*revocation["crls"], *crls], **kwargs)

    store.keywords = revocation
    return store


def _revision_ending_at(reader, end: int) -> int | None:
    """The revision whose cross-reference section the signature's byte range ends after: the last one that
    starts before ``end`` (not pyHanko's ``signed_revision``, the last that wrote the signature's object, which
    an update can declare again). None when there is none."""
    xrefs = reader.xrefs
    before = [r for r in range(xrefs.total_revisions) if xrefs.get_startxref_for_revision(r) < end]
    return max(before) if before else None


_TIMESTAMP_WIDGET_KEYS = {"/Type", "/Subtype", "/FT", "/T", "/TU", "/F", "/Rect", "/P", "/V"}
_DOCUMENT_TIMESTAMP_KEYS = {"/Type", "/Filter", "/SubFilter", "/Contents", "/ByteRange"}


_WHITE = b"\n\r "  # what pyHanko writes; readers differ on the rest (a vertical tab is white space to pyHanko only)
_OBJECT_START = re.compile(rb"(\d{1,10}) (\d{1,5}) obj(?=[\n\r <\[(/])")
# One token of an object as pyHanko writes it, in a syntax every reader reads alike: no comment, a hexadecimal
# string of digits only (pyHanko skips a comment inside one, poppler ends it at the first ">"), ">>" whole (pyHanko
# closes a dictionary at ">" and any byte), a number with one point at most, a literal string without an escaped
# line end or a carriage return. A literal string's parentheses are counted by ``_plain_syntax``.
_REGULAR = re.escape(bytes(c for c in range(0x21, 0x7F) if c not in b"()<>[]{}/%#"))
_TOKEN = re.compile(rb"[\n\r ]+|<<|>>|\[|\]|<[0-9A-Fa-f\n\r ]*>|\(|"
                    rb"(?:/(?:[" + _REGULAR + rb"]|#[0-9A-Fa-f]{2})*|[+-]?(?:\d+\.?\d*|\.\d+)|true|false|null|R)"
                    rb"(?![" + _REGULAR + rb"#])")
_STRING_PART = re.compile(rb"[^()\\\r]+|\\[nrtbf()\\]|\\[0-7]{1,3}|[()]")
_REVISION_END = re.compile(rb"startxref(?:\r\n|\r|\n)(\d{1,10})(?:\r\n|\r|\n)%%EOF(?:\r\n|\r|\n)?")
_XREF_KEYS = {"/Type", "/W", "/Size", "/Root", "/ID", "/Prev", "/Index", "/Length", "/Filter", "/Info"}


class _StrictReading:
    """The handler pyHanko's object parser asks while it reads one object of the file: strict (a key given
    twice is an error), and it resolves nothing (a stream's /Length by reference is refused before)."""
    strict = True

    def get_object(self, ref):
        from pyhanko.pdf_utils.misc import PdfReadError

        raise PdfReadError(f"a stream's /Length given by reference ({ref})")


def _tail_layout(data: bytes, start: int, reader, signed: int) -> str:
    """``_updates_as_written``, an object that cannot be read strictly said as what it is."""
    try:
        return _updates_as_written(data, start, reader, signed)
    except Exception as error:  # noqa: BLE001 - a visitor's file: an object pyHanko cannot read strictly
        return f"what a strict reading refuses ({error or type(error).__name__})"


def _updates_as_written(data: bytes, start: int, reader, signed: int) -> str:
    """What the bytes after the signed revision (from ``start``, where its byte range ends) hold that is not
    laid out as pyHanko writes an update, said as a reason; "" when nothing. Readers disagree about a file that
    is not: a viewer (poppler) takes the last "startxref" in the file, the first entry of an object listed twice,
    an object stream's offsets from its start, and rebuilds the cross-reference by scanning the file's lines when
    a section is wrong (finding objects hidden inside a stream's data); pyHanko does otherwise. So each update
    must be, and nothing else: indirect objects, one after another, each in a syntax every reader reads alike
    (``_plain_syntax``; streams of their stated /Length, no object stream), the last a cross-reference stream
    that lists each of them once at its offset (``_cross_reference``), then "startxref" to it and %%EOF; the
    file ends there. Every object
    new since the signature is reached from an object of the document's own (the catalog, a page, the form).
    Reading the objects strictly refuses a key given twice (pyHanko reads the first value, most viewers the
    last)."""
    from pyhanko.pdf_utils import generic

    then = reader.get_historical_resolver(signed).trailer_view
    previous = reader.xrefs.get_startxref_for_revision(signed)
    size = sized = int(then.raw_get("/Size"))  # the signed revision's, and the previous section's
    stream, at, revisions, reached, new = io.BytesIO(data), start, 0, set(), {}  # new: number -> its references
    while at < len(data):
        if (at := _skip_white(data, at)) == len(data):
            return "white space after the end of the file's last update"
        objects = {}  # offset: (number, generation, object)
        while found := _OBJECT_START.match(data, at):
            number, generation = int(found[1]), int(found[2])
            stream.seek(begin := _skip_white(data, found.end()))
            value = generic.read_object(stream, generic.Reference(number, generation, _StrictReading()))
            after = _skip_white(data, stream.tell())
            if isinstance(value, generic.StreamObject):
                problem, head = _stream_layout(data, value, stream.tell())
            else:
                problem, head = "", stream.tell()
            if problem := problem or _plain_syntax(data, begin, head):
                return f"object {number}: {problem}"
            if not data.startswith(b"endobj", after):
                return f"object {number} not closed by endobj"
            objects[found.start()] = number, generation, value
            at = _skip_white(data, after + len(b"endobj"))
        end = _REVISION_END.match(data, at)
        if end is None:
            what = "a cross-reference table" if data.startswith(b"xref", at) else f"bytes at offset {at}"
            return f"{what} where an update has objects or its end (startxref, %%EOF)"
        at, offset = end.end(), int(end[1])
        if problem := _cross_reference(objects, offset, previous, then, sized):
            return problem
        sized = int(objects[offset][2].raw_get("/Size"))
        for position, (number, _, value) in objects.items():
            if position == offset:
                continue  # the section, which lists every object
            if number >= size:
                new[number] = _references(value)
            else:
                reached |= _references(value)
        previous, revisions = offset, revisions + 1
    if revisions != reader.xrefs.total_revisions - 1 - signed:
        return "updates the cross-reference sections do not chain"
    pending = list(reached)  # new objects reached from the document's own, through each other
    while pending:
        for number in new.pop(pending.pop(), ()):
            pending.append(number)
            reached.add(number)
    if unreached := sorted(set(new) - reached):
        return f"an object the document does not refer to (object {unreached[0]})"
    return ""


def _plain_syntax(data: bytes, at: int, end: int) -> str:
    """Whether ``data[at:end]``, one object as pyHanko read it, is written in ``_TOKEN``'s syntax with its
    brackets balanced, said when not (where); "" when it is."""
    depth = []
    while at < end:
        token = _TOKEN.match(data, at, end)
        if token is None:
            return f"syntax other readers read otherwise at offset {at}"
        text, at = token[0], token.end()
        if text == b"(":  # a literal string: to its balanced closing parenthesis
            nested = 1
            while nested:
                part = _STRING_PART.match(data, at, end)
                if part is None:
                    return f"a string other readers read otherwise at offset {at}"
                nested += {b"(": 1, b")": -1}.get(part[0], 0)
                at = part.end()
        elif text in (b"<<", b"["):
            depth.append(b">>" if text == b"<<" else b"]")
        elif text in (b">>", b"]") and (not depth or depth.pop() != text):
            return f"brackets that do not match at offset {at - len(text)}"
    return "brackets left open" if depth else ""


def _skip_white(data: bytes, at: int) -> int:
    while at < len(data) and data[at] in _WHITE:
        at += 1
    return at


def _stream_layout(data: bytes, value, end: int) -> tuple[str, int]:
    """Whether a stream read from ``data`` up to ``end`` (after "endstream") holds exactly its direct /Length of
    bytes between "stream" and its end of line and "endstream" (pyHanko forgives a length one byte long, and
    a viewer searches for "endstream" when it is wrong), said when not ("" when it does), and where its
    dictionary ends (the white space before "stream" included)."""
    from pyhanko.pdf_utils import generic

    length, encoded = value.raw_get("/Length"), value.encoded_data
    if value.get("/Type") == "/ObjStm":
        return "an object stream (its objects' offsets are read otherwise by other readers)", end
    if not isinstance(length, generic.NumberObject) or len(encoded) != length:
        return "a stream whose data is not its /Length", end
    for eol in (b"\n", b"\r\n", b"\r", b""):  # before "endstream" (the data may end in a carriage return itself)
        close = end - len(b"endstream") - len(eol)
        if data[close:close + len(eol)] == eol and data[close - length:close] == encoded:
            for keyword in (b"stream\n", b"stream\r\n"):
                if data.startswith(keyword, close - length - len(keyword)):
                    return "", close - length - len(keyword)
    return "a stream whose data is not its /Length", end


def _cross_reference(objects: dict, offset: int, previous: int, then, size: int) -> str:
    """Whether the update's last object, at ``offset``, is a cross-reference stream as pyHanko writes one,
    listing each of ``objects`` once at its offset, its /Prev ``previous``, its /Root and /Info those of the
    signed trailer ``then``, its /Size ``size`` (the previous section's) or one past its highest object, said
    when not; "" when it is."""
    from pyhanko.pdf_utils import generic

    if not objects or offset != max(objects):
        return "a startxref that is not the update's last object"
    xref = objects[offset][2]
    if not isinstance(xref, generic.StreamObject) or xref.get("/Type") != "/XRef" or set(xref) - _XREF_KEYS:
        return "a cross-reference section that is not a plain stream (/Type /XRef)"
    widths, index = (_numbers(xref.raw_get(key)) if key in xref else None for key in ("/W", "/Index"))
    if (widths is None or len(widths) != 3 or widths[0] != 1 or not 1 <= widths[1] <= 8 or not 0 <= widths[2] <= 2):
        return "a cross-reference stream's /W other than [1 n m] (n up to 8, m up to 2)"
    if (not index or len(index) % 2 or min(index) < 0
            or any(index[i] < index[i - 2] + index[i - 1] for i in range(2, len(index), 2))
            or not all(index[i] > 0 for i in range(1, len(index), 2))):
        return "a cross-reference stream's /Index not in ascending order"
    for key in ("/Root", "/Info"):
        if (xref.raw_get(key) if key in xref else None) != (then.raw_get(key) if key in then else None):
            return f"another {key} in the trailer" if key in xref else f"no {key} in the trailer"
    if (xref.raw_get("/Prev") if "/Prev" in xref else None) != previous:
        return "a /Prev in the trailer that is not the previous section"
    if (xref.raw_get("/Filter") if "/Filter" in xref else "/FlateDecode") != "/FlateDecode":
        return "a cross-reference stream encoded otherwise than /FlateDecode"
    if xref.raw_get("/Size") != max(size, *(n + 1 for n, _, _ in objects.values())):
        return "a cross-reference stream whose /Size is not one past its highest object"
    if xref.raw_get("/Size") > size + len(objects) + 1:  # numbers as pyHanko gives them: the next free ones
        return "new objects numbered past the next free numbers (a /Size other readers refuse)"
    counts, width = index[1::2], sum(widths)
    if sum(counts) > len(objects) + 1:  # its objects and object 0, the head of the free list
        return "a cross-reference stream that lists more objects than its update has"
    numbers = [first + i for first, count in zip(index[::2], counts) for i in range(count)]
    entries = xref.encoded_data
    if "/Filter" in xref:
        inflate = zlib.decompressobj()
        entries = inflate.decompress(entries, len(numbers) * width + 1)
        if not inflate.eof or inflate.unconsumed_tail or inflate.unused_data:
            return "a cross-reference stream whose data is not its /Index"
    if len(entries) != len(numbers) * width:
        return "a cross-reference stream whose data is not its /Index"
    at = {position: (n, g) for position, (n, g, _) in objects.items()}
    listed = set()
    for k, entry_number in enumerate(numbers):
        entry = entries[k * width:(k + 1) * width]
        kind = entry[0]
        field_2 = int.from_bytes(entry[1:1 + widths[1]], "big")
        field_3 = int.from_bytes(entry[1 + widths[1]:], "big") if widths[2] else 0
        if kind == 0 and entry_number == 0 and field_2 == 0 and (field_3 == 65535 or not widths[2]):
            continue
        if kind != 1 or at.get(field_2) != (entry_number, field_3):
            return f"a cross-reference entry for object {entry_number} that is not an object of its update"
        listed.add(field_2)
    if listed != set(objects):
        return "an object its update's cross-reference stream does not list"
    return ""


def _numbers(value) -> list[int] | None:
    """A direct array of integers as a list; None when ``value`` is anything else."""
    from pyhanko.pdf_utils import generic

    items = list(list.__iter__(value)) if isinstance(value, generic.ArrayObject) else None
    return [int(n) for n in items] if items is not None and all(type(n) is generic.NumberObject for n in items) \
        else None


def _references(value) -> set[int]:
    """The numbers of the objects ``value`` refers to, at any depth."""
    from pyhanko.pdf_utils import generic

    found, pending = set(), [value]
    while pending:
        item = pending.pop()
        if isinstance(item, generic.IndirectObject):
            found.add(item.idnum)
        elif isinstance(item, dict):
            pending += dict.values(item)
        elif isinstance(item, list):
            pending += list.__iter__(item)
    return found


def _validation_only_after(reader, revision: int) -> bool:
    """Whether the updates after ``revision`` write again, of the objects in use then, only the catalog, its
    /DSS and its XMP metadata: validation data added after a document timestamp (what else they may hold,
    ``_added_after`` and ``_tail_layout`` have checked from the signature on)."""
    from pyhanko.pdf_utils import generic

    xrefs, then = reader.xrefs, reader.get_historical_resolver(revision)
    root = then.trailer_view.raw_get("/Root")
    catalog = then.get_object(root.reference)
    allowed = {root.idnum} | {catalog.raw_get(key).idnum for key in ("/DSS", "/Metadata")
                              if key in catalog and isinstance(catalog.raw_get(key), generic.IndirectObject)}
    in_use = {ref.idnum for r in range(revision + 1) for ref in xrefs.explicit_refs_in_revision(r)}
    return all(ref.idnum not in in_use or ref.idnum in allowed
               for r in range(revision + 1, xrefs.total_revisions) for ref in xrefs.explicit_refs_in_revision(r))


def _added_after(reader, signed: int) -> str:
    """What the revisions after the signed one add that is not validation data and a document timestamp (what
    PAdES-B-LT and B-LTA add), said as a reason; "" when nothing. Linear in the file: no difference analysis.

    Objects by number: one in use at the signed revision may be written again only as the catalog (gaining
    /DSS), the form and the pages (their /Fields and /Annots extended), or the XMP metadata (its dates); one
    new since may be written again only as the /DSS. The trailer keeps its /Root, /Info and /Encrypt. What the
    form and the pages gained must be invisible fields of document timestamps, read as the file ends (an entry's
    reference resolves to its object's last definition, whichever revision added the entry)."""

    xrefs = reader.xrefs
    if xrefs.hybrid_xrefs_present:
        return "hybrid cross-reference sections"
    then = reader.get_historical_resolver(signed)
    in_use = {}
    for revision in range(signed + 1):
        in_use.update({ref.idnum: ref for ref in xrefs.explicit_refs_in_revision(revision)})
        for ref in xrefs.refs_freed_in_revision(revision):
            in_use.pop(ref.idnum, None)
    root = then.trailer_view.raw_get("/Root")
    catalog = then.get_object(root.reference)
    acroform = catalog.raw_get("/AcroForm") if "/AcroForm" in catalog else None
    metadata = catalog.raw_get("/Metadata") if "/Metadata" in catalog else None
    ending = reader.get_historical_resolver(xrefs.total_revisions - 1).get_object(root.reference)
    dss = ending.raw_get("/DSS") if "/DSS" in ending else None
    written_since = set()
    for revision in range(signed + 1, xrefs.total_revisions):
        now = reader.get_historical_resolver(revision)
        for key in ("/Root", "/Info", "/Encrypt"):
            if (then.trailer_view.raw_get(key) if key in then.trailer_view else None) != (
                    now.trailer_view.raw_get(key) if key in now.trailer_view else None):
                return f"another {key} in the trailer"
        if xrefs.refs_freed_in_revision(revision):
            return "objects deleted"
        for ref in sorted(xrefs.explicit_refs_in_revision(revision), key=lambda ref: ref.idnum):  # one verdict a file
            if ref.idnum not in in_use:
                if ref.idnum in written_since and (dss is None or ref.idnum != dss.reference.idnum):
                    return f"object {ref.idnum} written again"
                written_since.add(ref.idnum)
                continue  # new since the signature: reachable only through what the checks below allow
            if ref != in_use[ref.idnum]:
                return f"object {ref.idnum} changed"
            before, after = then.get_object(ref), now.get_object(ref)
            if ref == root.reference:
                changed = _changed_keys(before, after, "/DSS")
            elif acroform is not None and ref == acroform.reference:
                changed = _changed_keys(before, after, "/Fields") or _appended(before, after, "/Fields")
            elif metadata is not None and ref == metadata.reference:
                # the XMP metadata, written again by pyHanko with a new date: anything else (its title is the
                # viewer's window title) is a change
                changed = "" if _xmp_but_dates(before) == _xmp_but_dates(after) is not None else "changed XMP metadata"
            elif _is_page(before):
                changed = _changed_keys(before, after, "/Annots") or _appended(before, after, "/Annots")
            else:
                changed = f"object {ref.idnum} changed"
            if changed:
                return changed
    return ""


def _is_page(value) -> bool:
    from pyhanko.pdf_utils import generic

    return isinstance(value, generic.DictionaryObject) and value.get("/Type") == "/Page"


_XMP_DATES = {"{http://ns.adobe.com/xap/1.0/}ModifyDate", "{http://ns.adobe.com/xap/1.0/}MetadataDate"}


def _xmp_but_dates(stream) -> bytes | None:
    """An XMP stream's content, canonical, without the dates an update writes (xmp:ModifyDate, MetadataDate);
    None when it is no stream or not XML."""
    from lxml import etree

    try:
        root = etree.fromstring(stream.data, etree.XMLParser(resolve_entities=False, no_network=True,
                                                             load_dtd=False, huge_tree=False))
    except Exception:  # noqa: BLE001 - a visitor's file: an unreadable stream compares as unequal
        return None
    for element in list(root.iter()):
        for name in _XMP_DATES & set(element.attrib):
            del element.attrib[name]
        if element.tag in _XMP_DATES:
            element.getparent().remove(element)
    return etree.tostring(root, method="c14n")


def _changed_keys(before, after, allowed: str) -> str:
    """The keys of a dictionary that differ between two revisions, but ``allowed``, said; "" when none."""
    def value(dictionary, key):
        return dictionary.raw_get(key) if key in dictionary else None

    keys = {key for key in {*before, *after} - {allowed} if value(before, key) != value(after, key)} \
        if hasattr(before, "raw_get") and hasattr(after, "raw_get") else {"its kind"}
    return f"a changed {', '.join(sorted(keys))} in the document's structure" if keys else ""


def _appended(before, after, key: str) -> str:
    """Whether ``after``'s array ``key`` is ``before``'s with invisible signature fields of document timestamps
    appended (what a document timestamp adds to the form and the page: no action, no appearance, no kids, a
    zero rectangle), said when not; "" when it is."""
    from pyhanko.pdf_utils import generic

    old = list(before.get(key, generic.ArrayObject()))
    new = list(after.get(key, generic.ArrayObject()))
    if new[:len(old)] != old:
        return f"a changed {key} array"
    for added in (item.get_object() if isinstance(item, generic.IndirectObject) else item for item in new[len(old):]):
        value = added.get("/V") if isinstance(added, generic.DictionaryObject) else None
        value = value.get_object() if isinstance(value, generic.IndirectObject) else value
        rect = [float(v) for v in added.get("/Rect", [1])] if isinstance(added, generic.DictionaryObject) else [1]
        if (not isinstance(added, generic.DictionaryObject) or set(added) - _TIMESTAMP_WIDGET_KEYS
                or added.get("/FT") != "/Sig" or added.get("/Subtype", "/Widget") != "/Widget" or any(rect)
                or not isinstance(value, generic.DictionaryObject) or value.get("/Type") != "/DocTimeStamp"
                or set(value) - _DOCUMENT_TIMESTAMP_KEYS):
            return f"an added entry in {key} that is not a document timestamp"
    return ""


def _out_of_date(start: datetime.datetime, end: datetime.datetime, judged: datetime.datetime | None,
                 found: Examination, unvouched: str) -> str:
    """Why an untrusted signer is untrusted when its certificate, valid from ``start`` to ``end``, was not valid
    on the day the signature is judged at (``judged``; now when None): said, and marked on ``found``; ""
    otherwise. ``unvouched`` says why no timestamp speaks for an earlier day."""
    judged = judged or datetime.datetime.now(datetime.UTC)
    if start <= judged <= end:
        return ""
    found.signer_out_of_date = True
    return (f"the signer's certificate was not valid on {judged:%Y-%m-%d} (it is valid from {start:%Y-%m-%d} to "
            f"{end:%Y-%m-%d}), and {unvouched}")


def _unsigned_parts(tree) -> list[str]:
    """What a DCC holds outside its signature's reach, said as a reason; [] when nothing."""
    from lxml import etree

    root = tree.getroot()
    found = []
    if tree.docinfo.doctype or tree.docinfo.internalDTD is not None:
        found.append("a document type declaration")
    nodes = [*root.itersiblings(preceding=True), *root.iter(), *root.itersiblings()]
    if any(isinstance(node, etree._Comment) for node in nodes):
        found.append("an XML comment")
    if any(isinstance(node, etree._ProcessingInstruction) for node in nodes):
        found.append("a processing instruction")
    if any(isinstance(node, etree._Entity) for node in nodes):
        found.append("an entity reference")
    signatures = root.findall(f".//{DS}Signature")
    if len(signatures) > 1:
        found.append(f"{len(signatures)} signatures")
    elif signatures:
        signature = signatures[0]
        if signature.getparent() is not root or root[-1] is not signature:
            found.append("a signature elsewhere than the last element of the certificate")
        properties = _xades_object(signature)
        extra = sorted({child.tag if isinstance(child.tag, str) else "text" for child in signature
                        if child.tag not in _SIGNATURE_CHILDREN and child is not properties})
        if extra:
            found.append("content inside the signature element (" + ", ".join(
                tag.replace(DS, "ds:") for tag in extra) + ")")
        if not _blank(signature.text) or not all(_blank(child.tail) for child in signature):
            found.append("text inside the signature element")
        if properties is not None:
            found += _xades_unsigned(properties)
        found += _unsigned_markup(signature)
        references = signature.findall(f"{DS}SignedInfo/{DS}Reference")
        whole = [r for r in references if r.get("URI") == ""]
        expected = {""} | ({f"#{_id(signature, f'{DS}KeyInfo')}", f"#{_id(properties[0], f'{XADES}SignedProperties')}"}
                           if properties is not None else set())
        # references to anything but the document and its XAdES properties: to content already said above
        if len(whole) != 1 or (not extra and (len(references) != len(expected)
                                              or {r.get("URI") for r in references} != expected)):
            found.append("a signature that does not sign the whole document")
    return found


# The attributes each element of a signature may carry where no digest covers it (ds:SignedInfo, the XAdES
# signed properties and a referenced ds:KeyInfo are covered): what signxml writes, nothing else
_UNSIGNED_ATTRIBUTES = {f"{DS}Signature": {"Id"}, f"{DS}SignatureValue": set(), f"{DS}KeyInfo": {"Id"},
                        f"{DS}X509Data": set(), f"{DS}X509Certificate": set(), f"{DS}Object": set(),
                        f"{XADES}QualifyingProperties": {"Target"}, f"{XADES}UnsignedProperties": set(),
                        f"{XADES}UnsignedSignatureProperties": set(), f"{XADES}SignatureTimeStamp": {"Id"},
                        f"{DS}CanonicalizationMethod": {"Algorithm"}, f"{XADES}EncapsulatedTimeStamp": set()}
# an identifier as signxml makes one (its kind, eight hexadecimal digits), the timestamp's as reports.signing
_SIGNXML_ID = re.compile(r"SignXML(?:Signature|Certificate)[0-9A-F]{8}(?:-TimeStamp)?")
_BASE64_TEXT = {f"{DS}SignatureValue", f"{DS}X509Certificate", f"{XADES}EncapsulatedTimeStamp"}
_SIGNATURE_NAMESPACES = {("ds", DS[1:-1]), ("xades", XADES[1:-1])}


def _unsigned_markup(signature) -> list[str]:
    """What the signature element's unsigned elements carry beyond what signxml writes, said: an attribute, a
    namespace declared, or base64 text with other characters (signxml and asn1crypto read past them, so they
    could say anything while the signature verifies); [] when nothing."""
    found = []
    pending = [signature]
    while pending:
        element = pending.pop()
        if not isinstance(element.tag, str) or element.tag in (f"{DS}SignedInfo", f"{XADES}SignedProperties"):
            continue
        pending += list(element)
        allowed = _UNSIGNED_ATTRIBUTES.get(element.tag)
        if allowed is None:
            continue  # content of its own, said by the rules on what the signature holds
        declared = set(element.nsmap.items()) - set(element.getparent().nsmap.items())
        if set(element.attrib) - allowed or declared - (_SIGNATURE_NAMESPACES if element is signature else set()):
            found.append(f"an unsigned attribute or namespace on {_prefixed(element.tag)}")
        elif not all(_SIGNXML_ID.fullmatch(element.get(name).removeprefix("#"))
                     for name in ("Id", "Target") if name in element.attrib):
            found.append(f"an identifier signxml does not write on {_prefixed(element.tag)}")
        elif element.tag in _BASE64_TEXT and _base64(element.text) is None:
            found.append(f"characters other than base64 in {_prefixed(element.tag)}")
        elif element.tag == f"{XADES}EncapsulatedTimeStamp" and (extra := _token_extras(_base64(element.text))):
            found.append(extra)
    return sorted(set(found))


def _blank(text: str | None) -> bool:
    """Whether ``text`` is XML's white space only (Python's str.strip also drops no-break and other spaces)."""
    return re.fullmatch(r"[ \t\r\n]*", text or "") is not None


def _token_extras(der: bytes) -> str:
    """What an RFC 3161 token holds that its authority's signature does not cover, said: an unsigned attribute,
    a CRL, a certificate outside the authority's chain (any could say anything while the token verifies); ""
    when nothing, or when the token cannot be read (its check says so)."""
    from asn1crypto import cms

    try:
        token = cms.ContentInfo.load(der)
        if der[len(token.dump()):].strip(b"\0"):  # a PDF's /Contents pads the token with zero bytes, nothing else
            return "bytes after a timestamp's token"
        signed = token["content"]
        infos, carried = signed["signer_infos"], signed["certificates"].native and list(signed["certificates"])
        extras = len(infos) != 1 or bool(infos[0]["unsigned_attrs"].native) or bool(signed["crls"].native)
        sid = infos[0]["sid"].chosen if len(infos) == 1 else None
        certificates = [choice.chosen for choice in carried or ()]
    except Exception:  # noqa: BLE001 - an unreadable token vouches for nothing, as its check says
        return ""
    if extras or any(choice.name != "certificate" for choice in carried or ()):
        return "unsigned attributes in a timestamp's token"

    def signs(certificate) -> bool:
        if isinstance(sid, cms.IssuerAndSerialNumber):
            return certificate.issuer == sid["issuer"] and certificate.serial_number == sid["serial_number"].native
        return certificate.key_identifier == sid.native

    if not all(signs(c) or any(o is not c and o.issuer == c.subject for o in certificates) for c in certificates):
        return "a certificate in a timestamp's token outside its authority's chain"
    return ""


def _prefixed(tag: str) -> str:
    return tag.replace(DS, "ds:").replace(XADES, "xades:")


def _base64(text: str | None) -> bytes | None:
    """Base64 text as XML Signature writes it (its alphabet, padding and XML's white space only) decoded; None
    when it holds anything else (bits set past the last byte: signxml's schema check refuses them)."""
    try:
        return base64.b64decode(re.sub(r"[ \t\r\n]", "", text or ""), validate=True)
    except ValueError:
        return None


def _id(parent, tag: str) -> str | None:
    """The Id of ``parent``'s child ``tag`` (the one there is), None when there is none or several."""
    children = [] if parent is None else parent.findall(tag)
    return children[0].get("Id") if len(children) == 1 and children[0].get("Id") else None


def _xades_object(signature):
    """The signature's one ds:Object when it holds just its XAdES properties (QualifyingProperties naming this
    signature); None otherwise (any other ds:Object is content the signature does not cover)."""
    objects = signature.findall(f"{DS}Object")
    if len(objects) != 1 or len(objects[0]) != 1:
        return None
    qualifying = objects[0][0]
    if qualifying.tag != f"{XADES}QualifyingProperties" or not signature.get("Id") \
            or qualifying.get("Target") != f"#{signature.get('Id')}":
        return None
    return objects[0]


def _xades_unsigned(properties) -> list[str]:
    """What the XAdES object holds that neither the signature covers nor is a signature timestamp, said."""
    qualifying = properties[0]
    parts = [child.tag for child in qualifying]
    if parts not in ([f"{XADES}SignedProperties"], [f"{XADES}SignedProperties", f"{XADES}UnsignedProperties"]):
        return ["unsigned content among the signature's properties"]
    allowed = {f"{XADES}UnsignedProperties": [f"{XADES}UnsignedSignatureProperties"],
               f"{XADES}UnsignedSignatureProperties": [f"{XADES}SignatureTimeStamp"],
               f"{XADES}SignatureTimeStamp": [f"{DS}CanonicalizationMethod", f"{XADES}EncapsulatedTimeStamp"],
               f"{DS}CanonicalizationMethod": [], f"{XADES}EncapsulatedTimeStamp": []}
    unsigned = [properties, qualifying, *(qualifying[1].iter() if len(parts) == 2 else ())]
    for element in unsigned:
        if element in (properties, qualifying):
            children_ok = True
        else:
            children_ok = [child.tag for child in element] == allowed.get(element.tag, None)
        text_ok = element.tag == f"{XADES}EncapsulatedTimeStamp" or _blank(element.text)
        if not children_ok or not text_ok or (element is not properties and not _blank(element.tail)):
            return ["unsigned content among the signature's properties"]
    return []


def _examine_dcc(data: bytes, roots: list[str], found: Examination, timestamp_roots: list[str] | None = None,
                 at: datetime.datetime | None = None, crls: list[bytes] = ()) -> None:
    from cryptography import x509
    from cryptography.x509.oid import NameOID
    from lxml import etree
    from signxml import InvalidInput, InvalidSignature

    parser = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False, remove_comments=False,
                             remove_pis=False, load_dtd=False)
    try:
        tree = etree.parse(io.BytesIO(data), parser)
    except etree.XMLSyntaxError as error:
        found.problems.append(f"the XML cannot be read ({error})")
        return
    root = tree.getroot()
    certificates = root.findall(f"{DS}Signature/{DS}KeyInfo/{DS}X509Data/{DS}X509Certificate")
    if root.find(f".//{DS}Signature") is None or not certificates:
        found.problems.append("the DCC carries no XML signature with its signer's certificate")
        _named(root, found)
        return
    found.signed = True
    try:
        carried = [x509.load_der_x509_certificate(base64.b64decode("".join((c.text or "").split())))
                   for c in certificates]
    except ValueError as error:
        found.problems.append(f"the signer's certificate in the DCC cannot be read ({error})")
        return
    leaf = _end_entity(carried)
    found.signer = _signer_name(*(", ".join(a.value for a in leaf.subject.get_attributes_for_oid(oid))
                                  for oid in (NameOID.COMMON_NAME, NameOID.ORGANIZATION_NAME)))
    unsigned = _unsigned_parts(tree)
    if unsigned:
        found.problems.append("the DCC holds what its signature does not cover: " + ", ".join(unsigned))
        _named(root, found)
        return
    signature = root.find(f"{DS}Signature")
    xades = _xades_object(signature) is not None
    if xades:
        _dcc_timestamp(signature, timestamp_roots if timestamp_roots is not None else roots, at, found)
    judged = found.timestamped_at or at
    try:
        verified, found.trusted = _verified_dcc(data, roots, leaf, xades, judged)
    except (InvalidSignature, InvalidInput) as error:
        found.problems.append(f"the DCC was changed after it was signed ({error})")
        _named(root, found)
        return
    except etree.DocumentInvalid as error:  # signxml's schema of XML-DSig: the signature is not one
        found.problems.append(f"the DCC's signature is not an XML signature as XML-DSig defines it ({error})")
        _named(root, found)
        return
    issuers = [*carried, *(x509.load_pem_x509_certificate(pem.encode()) for pem in roots)]
    revoked = _revocation(leaf, issuers, crls, judged or datetime.datetime.now(datetime.UTC))
    if revoked:
        found.trusted, found.revoked = False, True
        found.problems.append(revoked)
    elif not found.trusted:
        found.problems.append(_out_of_date(leaf.not_valid_before_utc, leaf.not_valid_after_utc, judged, found,
                                           "no trusted timestamp in the DCC's XML signature proves it older")
                              or "the signer's certificate does not chain to the laboratory's root")
    found.intact = True
    if xades:
        found.level = "B-T" if found.timestamped_at else "B-B"
        when = signature.findtext(f"{DS}Object/{XADES}QualifyingProperties/{XADES}SignedProperties/"
                                  f"{XADES}SignedSignatureProperties/{XADES}SigningTime")
        try:
            found.signed_at = datetime.datetime.fromisoformat((when or "").strip())
        except ValueError:
            found.problems.append("the DCC's signature states a signing time no calendar holds")
    _named(verified.signed_xml, found)  # what was signed names the revision, not what surrounds it


def revoked_by(crl, certificate, issuers):
    """The entry of ``crl`` (cryptography's) for ``certificate`` when the CRL is its issuer's, signed by the key
    of that issuer (one of ``issuers``); None otherwise. Shared with readiness (reports/signing_keys.py)."""
    if crl.issuer != certificate.issuer or not any(
            c.subject == crl.issuer and crl.is_signature_valid(c.public_key()) for c in issuers):
        return None
    return crl.get_revoked_certificate_by_serial_number(certificate.serial_number)


def _revocation(leaf, issuers: list, crls: list[bytes], judged: datetime.datetime) -> str:
    """Why the DCC's signer is revoked at ``judged`` by one of the laboratory's CRLs (signed by its issuer, one of
    ``issuers``), said; "" when none lists it."""
    from cryptography import x509

    for data in crls:
        try:
            entry = revoked_by(x509.load_der_x509_crl(data), leaf, issuers)
        except (ValueError, TypeError):
            continue
        if entry is not None and entry.revocation_date_utc < judged:
            return (f"the signer's certificate was revoked on {entry.revocation_date_utc:%Y-%m-%d %H:%M} UTC, before "
                    f"the moment the signature is judged at ({judged:%Y-%m-%d %H:%M} UTC)")
    return ""


def _dcc_timestamp(signature, timestamp_roots: list[str], at: datetime.datetime | None, found: Examination) -> None:
    """XAdES-T: the signature timestamp over the DCC's ds:SignatureValue, when there is one, intact and from a
    trusted authority: its time and authority on ``found``; said when it does not vouch."""
    import asyncio

    from asn1crypto import cms
    from lxml import etree
    from pyhanko.sign.validation.generic_cms import validate_tst_signed_data
    from pyhanko.sign.validation.status import TimestampSignatureStatus
    from pyhanko_certvalidator import ValidationContext

    stamp = signature.find(f"{DS}Object/{XADES}QualifyingProperties/{XADES}UnsignedProperties/"
                           f"{XADES}UnsignedSignatureProperties/{XADES}SignatureTimeStamp")
    if stamp is None:
        return
    method = stamp.find(f"{DS}CanonicalizationMethod")
    try:
        if method is None or method.get("Algorithm") != _EXCLUSIVE_C14N:
            raise ValueError("its canonicalisation is not exclusive XML canonicalisation")
        token = cms.ContentInfo.load(_base64(stamp.findtext(f"{XADES}EncapsulatedTimeStamp")) or b"", strict=True)
        value = etree.tostring(signature.find(f"{DS}SignatureValue"), method="c14n", exclusive=True)
        status = TimestampSignatureStatus(**asyncio.run(validate_tst_signed_data(
            token["content"], ValidationContext(trust_roots=_certificates(timestamp_roots), allow_fetching=False,
                                                moment=at),
            lambda algorithm: hashlib.new(algorithm, value).digest())))
    except Exception as error:  # noqa: BLE001 - a visitor's file: a token that cannot be read vouches for nothing
        found.problems.append(f"the DCC's signature timestamp cannot be read ({type(error).__name__})")
        return
    if status.intact and status.valid and status.trusted:
        found.timestamped_at = status.timestamp.astimezone(datetime.UTC)
        names = status.signing_cert.subject.native
        found.timestamped_by = _signer_name(names.get("common_name", ""), names.get("organization_name", ""))
    else:
        found.problems.append("the DCC's signature timestamp is not intact or not from a trusted timestamp "
                              "authority: the signature is judged at the time of checking")


def _end_entity(carried: list):
    """The signer among the certificates a signature carries, in whatever order XML-DSig lets them come: the
    one that issued none of the others (the first, when that does not single one out)."""
    issuers = {c.issuer for c in carried}
    ends = [c for c in carried if c.subject not in issuers]
    return ends[0] if len(ends) == 1 else carried[0]


def _verified_dcc(data: bytes, roots: list[str], leaf, xades: bool, judged: datetime.datetime | None):
    """signxml's verification (XAdES's, which also checks the signed properties and the signer's certificate
    digest, for a DCC that has them) and whether it is trusted: by the laboratory's roots at the moment
    ``judged`` (default now), else by the certificate the DCC carries (intact, not trusted). The result for
    the whole document, and that flag. Raises signxml's InvalidSignature when the signed bytes changed."""
    from signxml import InvalidCertificate, SignatureConfiguration, XMLVerifier
    from signxml.xades import XAdESSignatureConfiguration, XAdESVerifier

    def verified(moment, **where):
        if xades:
            results = XAdESVerifier().verify(data, expect_config=XAdESSignatureConfiguration(
                verification_time=moment), **where)
            return next(r for r in results if r.signed_xml is not None and r.signed_xml.tag.endswith(
                "digitalCalibrationCertificate"))
        return XMLVerifier().verify(data, expect_config=SignatureConfiguration(
            expect_references=1, verification_time=moment), **where)

    if roots:
        handle = tempfile.NamedTemporaryFile("w", prefix="lab-trust-", suffix=".pem", delete=False)
        try:
            with handle:
                handle.write("".join(roots))
            return verified(judged, ca_pem_file=handle.name), True
        except InvalidCertificate:  # a subclass of InvalidSignature: the chain, not the bytes
            pass
        finally:
            os.unlink(handle.name)
    # intact or not, by the certificate the DCC carries, as of a moment that certificate was valid: a signer
    # whose certificate has expired (or is not valid yet) is untrusted for its dates, never a changed file
    return verified(leaf.not_valid_before_utc, x509_cert=leaf), False


def _signer_name(common_name: str, organization: str) -> str:
    """A signer as a person reads it: its common name, and its organisation where the name does not say it."""
    if organization and organization not in common_name:
        return f"{common_name} ({organization})" if common_name else organization
    return common_name


# The refTypes of the certificate's number and revision among the DCC's coreData identifications (reports/dcc.py).
_NUMBER_REF, _REVISION_REF = "camcal_certificateNumber", "camcal_certificateRevision"


def _named(root, found: Examination) -> None:
    """The number and revision a DCC names: its coreData identifications of those refTypes (a DCC whose
    uniqueIdentifier is its UUID, since #33) or, in a DCC issued before, its unique identifier
    ("CAL-2026-0001-rev0")."""
    if root is None:
        return
    core = root.find(f"{DCC_NS}administrativeData/{DCC_NS}coreData")
    if core is None:
        return
    stated = {}
    for identification in core.findall(f"{DCC_NS}identifications/{DCC_NS}identification"):
        value = identification.find(f"{DCC_NS}value")
        if identification.get("refType") in (_NUMBER_REF, _REVISION_REF) and value is not None:
            stated.setdefault(identification.get("refType"), (value.text or "").strip())
    if _NUMBER_REF in stated or _REVISION_REF in stated:
        number, revision = stated.get(_NUMBER_REF, ""), stated.get(_REVISION_REF, "")
    else:
        identifier = core.find(f"{DCC_NS}uniqueIdentifier")
        text = (identifier.text or "").strip() if identifier is not None else ""
        number, _, revision = text.rpartition("-rev")
    if number and revision.isdigit():
        found.number, found.revision = number, int(revision)
