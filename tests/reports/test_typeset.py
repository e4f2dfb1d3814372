"""Tables set as lines of text (reports/typeset.py): exact blanks, columns that line up in the font's own
units, and on the issued PDF, read back by poppler, to a small fraction of a point."""

import re
import subprocess
from collections import defaultdict

import pytest

from reports.typeset import GAP_EM, SPACES, Column, Span, face, typeset


@pytest.mark.parametrize("name", ["regular", "bold"])
def test_every_blank_from_the_column_gap_to_ten_em_is_exact_and_made_of_spaces(name):
    font = face(name)
    for units in range(round(GAP_EM * font.units_per_em), 10 * font.units_per_em):
        blank = font.blank(units)
        assert font.width(blank) == units and set(blank) <= set(SPACES), units


def ends(line: str, font) -> list[int]:
    """Where each run of non-space text ends, in font units from the start of the line."""
    return [font.width(line[:m.end()]) for m in re.finditer(r"[^" + SPACES + "]+(?: [^" + SPACES + "]+)*", line)]


def test_right_aligned_cells_end_at_one_position_and_decimals_share_their_point():
    regular, bold = face("regular"), face("bold")
    columns = [Column(("β", "(°)"), "decimal"), Column(("(1)", "measured")), Column(("Bank",), "left")]
    rows = [["7.5", "−0.829", "I"], ["15", "0.677", "II"], ["22.5", "12.000", None]]
    table = typeset(columns, [rows, [[Span("Mean", 2), "IV"]]])
    lines = table.groups[0].split("\n")
    assert len(lines) == 3 and all(set(line[:3]) <= set(SPACES) for line in lines)  # the inset
    # the decimal points of 7.5 and 22.5 at one place, and 15 ends where their whole parts end
    points = {regular.width(line[:line.index(".")]) for line in (lines[0], lines[2])}
    assert len(points) == 1
    assert regular.width(lines[1][:lines[1].index("15") + 2]) == points.pop()
    # the right-aligned column: every value ends where the bold header ends
    value_ends = {ends(line, regular)[1] for line in lines}
    header_ends = {ends(line, bold)[1] for line in table.head.split("\n")}
    assert len(value_ends) == 1 and value_ends == header_ends
    # the left-aligned column starts at one place, and the span starts at the first column's start
    starts = {regular.width(line[:line.index(cell)]) for line, cell in zip(lines, ("I", "II"))}
    mean = table.groups[1]
    assert len(starts) == 1 and starts == {regular.width(mean[:mean.index("IV")])}
    assert regular.width(mean[:mean.index("Mean")]) == round(GAP_EM * regular.units_per_em)
    assert table.width_em * regular.units_per_em >= regular.width(mean)


def test_what_the_font_cannot_set_is_refused_by_name():
    with pytest.raises(ValueError, match="font has no '\u4e00'"):
        typeset([Column(("x",))], [[["\u4e00"]]])
    with pytest.raises(ValueError, match="wider than its 1 columns"):
        typeset([Column(("x",)), Column(("y",))], [[["1", "2"], [Span("a long footnote", 1)]]])


def test_the_issued_tables_line_up_on_the_page(issued, tmp_path):
    path = tmp_path / "certificate.pdf"
    path.write_bytes(bytes(issued.pdf))
    boxes = subprocess.run(["pdftotext", "-bbox", str(path), "-"], capture_output=True, check=True, text=True).stdout
    pages = boxes.split("</page>")
    page = next(p for p in pages if "compensated" in p and "averaged" in p)  # Table 8's page
    words = [(float(y), float(x_max), word) for y, x_max, word in
             re.findall(r'yMin="([\d.]+)" xMax="([\d.]+)" yMax="[\d.]+">([^<]*)<', page)]
    lines = defaultdict(list)
    for y, x, word in words:
        lines[round(y, 1)].append((x, word))
    header = next([x for x, _ in sorted(line)] for line in lines.values()
                  if [w for _, w in sorted(line)] == ["β", "(1)", "(2)", "(3)", "(4)", "(5)", "(6)", "(7)"])
    # Table 8's rows: β and the seven columns; every column's figures end at one place, under their header
    rows = [[x for x, _ in sorted(line)] for line in lines.values()
            if len(line) == 8 and all(re.fullmatch(r"−?\d+(\.\d+)?", w) for _, w in line)]
    assert len(rows) >= 12  # both banks at every angle
    for column in range(1, 8):
        edges = [row[column] for row in rows]
        assert max(edges) - min(edges) < 0.1, (column, edges)  # points; a hairline is 0.4
        assert abs(header[column] - sum(edges) / len(edges)) < 0.15, column
    text = subprocess.run(["pdftotext", str(path), "-"], capture_output=True, check=True, text=True).stdout
    for title in ("(D₂ − D₁)/2", "f tan ε", "ΔF·tan β", "compensated", "Mean of the fit angles", "Bank II"):
        assert title in text, title
