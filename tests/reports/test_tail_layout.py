"""The syntax an update after a PDF's signature may use (reports/examination.py, ``_plain_syntax`` and
``_stream_layout``), object by object: what pyHanko writes passes; what pyHanko and a viewer read otherwise
(tests/reports/test_outsider_3.py and test_outsider_4.py hold whole files of each kind) does not."""
import io

import pytest
from pyhanko.pdf_utils import generic

from reports import examination

WRITTEN_BY_PYHANKO = [
    b"<<\n/Type /Catalog\n/Pages 1 0 R\n/DSS 1120 0 R\n>>",
    b"<</Type /Annot/Subtype /Widget/F 132/Rect [0 0 0 0]/T (Timestamp-1)/V 1125 0 R>>",
    b"<</Type /DocTimeStamp/Contents <0a1B 2c>/ByteRange [0 168448 175446 534]/M (D:20261224174311+00'00')>>",
    b"[ -1.5 .25 +3 0.5 true false null /A#20B ]",
    b"(a (balanced) string with \\(escapes\\) \\\\ \\n \\101)",
]
READ_OTHERWISE = {
    b"<</Contents <0a1b% a comment in a hexadecimal string>>>": "syntax",
    b"<</Contents 6 0 R >\n": "syntax",  # a dictionary closed by one ">"
    b"<</Root 2\x0b0\x0bR>>": "syntax",  # a vertical tab: white space to pyHanko, not to poppler
    b"<</F 1.3.2>>": "syntax",
    b"<</A 1 % a comment\n>>": "syntax",
    b"<</A /B#2>>": "syntax",  # a name's # without two hexadecimal digits
    b"<</A (a line\rend)>>": "a string",
    b"<</A (an escaped \\\nline end)>>": "a string",
    b"<</A [1 2>>": "brackets",
    b"<</A [1 2]": "brackets left open",
}


@pytest.mark.parametrize("text", WRITTEN_BY_PYHANKO)
def test_what_pyhanko_writes_is_plain(text):
    assert examination._plain_syntax(text, 0, len(text)) == ""


@pytest.mark.parametrize("text, said", READ_OTHERWISE.items())
def test_what_readers_read_otherwise_is_refused(text, said):
    assert examination._plain_syntax(text, 0, len(text)).startswith(said)


def _stream(data: bytes, eol: bytes = b"\n", length: int | None = None) -> tuple[bytes, object, int]:
    """An object's bytes holding one stream of ``data``, the stream pyHanko reads there, and where it ends."""
    text = b"<</Length %d>>\nstream\n" % (len(data) if length is None else length) + data + eol + b"endstream\nendobj"
    reader = io.BytesIO(text)
    value = generic.read_object(reader, generic.Reference(1, 0, examination._StrictReading()))
    return text, value, reader.tell()


@pytest.mark.parametrize("data", [b"plain", b"ends in a carriage return\r", b"ends in a line feed\n", b""])
def test_a_stream_of_its_length_is_laid_out_whatever_its_last_byte(data):
    text, value, end = _stream(data)
    assert examination._stream_layout(text, value, end) == ("", text.index(b"stream\n"))


def test_a_stream_whose_length_reaches_past_its_end_of_line_is_refused():
    """/Length 5 over "data" and no EOL before "endstream": pyHanko reads "datae", finds "endstream" one byte
    back and forgives it (keeping 4 bytes); a reader that takes /Length keeps the "e". (/Length 5 over "data"
    and an EOL is the data and the EOL, as every reader reads it.)"""
    text, value, end = _stream(b"data", eol=b"", length=5)
    assert value.encoded_data == b"data"
    assert examination._stream_layout(text, value, end)[0] == "a stream whose data is not its /Length"
    text, value, end = _stream(b"data", length=5)
    assert examination._stream_layout(text, value, end) == ("", text.index(b"stream\n"))
