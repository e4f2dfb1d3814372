"""Tables of figures typeset as lines of text, for the certificate.

WeasyPrint lays out every table cell as a box of its own, about a millisecond
each: Tables 5 and 8 of a two-plate certificate have some 700 cells, which
would add half a second to every render. Here a table is set as one line of
text per row, in the certificate's own font (DejaVu Sans, shipped in
``static/fonts``): each cell is placed at its column's position exactly, by
padding with the font's own fixed-width spaces (figure space, thin space, ...)
chosen from the font's advance widths. The stylesheet turns kerning and
ligatures off (``.lines-table``), so a line is as wide as the sum of its
characters' advances, and the columns line up to a small fraction of a point.

Columns are right-aligned, left-aligned, or aligned on the decimal point
(β of 7.5, 15 and 22.5 degrees). The header is set in the bold face to the
same positions.
"""

import functools
from dataclasses import dataclass

from django.contrib.staticfiles import finders
from fontTools.ttLib import TTFont

FACES = {"regular": "fonts/DejaVuSans.ttf", "bold": "fonts/DejaVuSans-Bold.ttf"}
# Spaces of fixed width (never stretched in preformatted text): space, en, em, three-, four- and
# six-per-em, figure, punctuation, thin and hair spaces, and the medium mathematical space.
SPACES = " \u2002\u2003\u2004\u2005\u2006\u2007\u2008\u2009\u200a\u205f"
GAP_EM = 1.4  # between columns, and before the first: above every width the spaces cannot make exactly


class Face:
    """A font's advance widths (font units) and exact blanks made of its spaces."""

    def __init__(self, path: str):
        font = TTFont(path, lazy=True)
        self.units_per_em = font["head"].unitsPerEm
        cmap, metrics = font.getBestCmap(), font["hmtx"]
        self._advance = {chr(code): metrics[name][0] for code, name in cmap.items()}
        coins = sorted({self._advance[s]: s for s in SPACES if s in self._advance}.items())
        self._largest = coins[-1]
        # the fewest spaces summing to each width up to three em (coin change); wider blanks add the
        # widest space first
        self._limit = 3 * self.units_per_em
        best = [""] + [None] * self._limit
        for n in range(1, self._limit + 1):
            options = [best[n - width] + space for width, space in coins if width <= n and best[n - width] is not None]
            best[n] = min(options, key=len) if options else None
        self._blanks = best

    def width(self, text: str) -> int:
        try:
            return sum(self._advance[c] for c in text)
        except KeyError as missing:
            raise ValueError(f"the certificate's font has no {missing.args[0]!r} for {text!r}") from None

    def blank(self, units: int) -> str:
        """Spaces exactly ``units`` wide."""
        width, space = self._largest
        widest = max(0, -(-(units - self._limit) // width))  # bring the rest under the table's limit
        rest = units - widest * width
        if rest < 0 or self._blanks[rest] is None:
            raise ValueError(f"no blank of exactly {units} font units")
        return space * widest + self._blanks[rest]


@functools.cache
def face(name: str) -> Face:
    return Face(finders.find(FACES[name]))


@dataclass(frozen=True)
class Column:
    title: tuple[str, ...]  # the header's lines
    align: str = "right"  # "right", "left" or "decimal"


@dataclass(frozen=True)
class Span:
    """A cell over ``columns`` columns from where it stands, left-aligned (a group's name, a footnote row)."""

    text: str
    columns: int


@dataclass(frozen=True)
class Typeset:
    head: str  # the header's lines, to be set in bold
    groups: list  # each group of rows as one text of lines
    width_em: float


def typeset(columns: list[Column], groups: list[list[list]]) -> Typeset:
    """Set ``groups`` of rows (each row a list of cells: text, ``Span`` or None) under ``columns``."""
    regular, bold = face("regular"), face("bold")
    em = regular.units_per_em
    if bold.units_per_em != em:
        raise ValueError("the regular and bold faces differ in units per em")
    gap = round(GAP_EM * em)
    rows = [row for group in groups for row in group]

    def parts(text: str) -> tuple[str, str]:
        whole, point, fraction = text.partition(".")
        return whole, point + fraction

    # each column's extent: the widest cell, with the decimal columns' whole and fractional parts apart
    starts, decimals, ends, x = [], [], [], gap
    for index, column in enumerate(columns):
        cells = [row[index] for row in rows if index < len(row) and isinstance(row[index], str)]
        title = max((bold.width(line) for line in column.title), default=0)
        if column.align == "decimal":
            whole = max((regular.width(parts(c)[0]) for c in cells), default=0)
            fraction = max((regular.width(parts(c)[1]) for c in cells), default=0)
            width = max(whole + fraction, title)
            decimals.append(x + width - fraction)
        else:
            width = max([title] + [regular.width(c) for c in cells])
            decimals.append(None)
        starts.append(x)
        ends.append(x + width)
        x += width + gap

    def place(index: int, text: str, font: Face) -> int:
        column = columns[index]
        if column.align == "left":
            return starts[index]
        if column.align == "decimal" and font is regular:
            return decimals[index] - regular.width(parts(text)[0])
        return ends[index] - font.width(text)

    def line(cells: list, font: Face) -> str:
        out, at, index = [], 0, 0
        for cell in cells:
            if isinstance(cell, Span):
                start, text = starts[index], cell.text
                if start + font.width(text) > ends[index + cell.columns - 1]:
                    raise ValueError(f"{text!r} is wider than its {cell.columns} columns")
                index += cell.columns
            else:
                text, start = cell or "", place(index, cell or "", font)
                index += 1
            if text:
                out.append(font.blank(start - at) + text)
                at = start + font.width(text)
        return "".join(out)

    height = max(len(column.title) for column in columns)
    head = "\n".join(line([(c.title[i] if i < len(c.title) else "") for c in columns], bold) for i in range(height))
    return Typeset(head=head, groups=["\n".join(line(row, regular) for row in group) for group in groups],
                   width_em=round(x / em, 3))  # with the gap as inset on both sides
