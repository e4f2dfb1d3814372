"""The rows of a workbook's first sheet, read by openpyxl, in a module that stands alone.

It imports nothing of its package and no numpy, so that a confined child process (common/confined.py)
loads this one file to read an untrusted workbook within a few seconds of CPU and 256 MB; the readers
(readers.py) call it in process when no confined reader is installed (the command line).
"""

import datetime
import io
import time


class SheetError(Exception):
    """A workbook refused at a line, for a reason (the readers name the file)."""

    def __init__(self, line: int, reason: str):
        super().__init__(reason)
        self.line, self.reason = line, reason


def rows(data: bytes, *, max_columns: int, max_rows: int, max_seconds: float) -> list[tuple[int, list]]:
    """The first sheet's rows as (line, cells), at most ``max_columns`` wide and without their empty cells at
    the end; blank rows left out but counted toward ``max_rows``. The sheet's declared <dimension> (which may
    say A1:XFD1048576) is ignored: rows are read as they are in the file."""
    # openpyxl is imported here so that CSV users never pay for it; with defusedxml installed it parses the
    # workbook's XML defensively.
    import openpyxl

    found = []
    try:
        workbook = openpyxl.load_workbook(io.BytesIO(data), read_only=True, data_only=True)
        try:
            sheet = workbook.worksheets[0]
            sheet.reset_dimensions()
            deadline = time.monotonic() + max_seconds
            for line, cells in enumerate(sheet.iter_rows(max_col=max_columns, values_only=True), start=1):
                if line > max_rows:
                    raise SheetError(line, f"more than {max_rows} rows, blank ones included")
                if time.monotonic() > deadline:  # the last guard: the readers' caps keep far below it
                    raise SheetError(line, f"reading the workbook took more than {max_seconds:g} s; save the "
                                           "r-table alone in a new workbook")
                cells = list(cells)
                while cells and (cells[-1] is None or cells[-1] == ""):
                    cells.pop()
                if cells:
                    found.append((line, cells))
        finally:
            workbook.close()
    except SheetError:
        raise
    except Exception as exc:  # noqa: BLE001 - any failure of a third-party parser on untrusted bytes
        raise SheetError(1, f"not a readable .xlsx workbook ({type(exc).__name__})") from None
    return found


def rows_or_error(data: bytes, **limits) -> dict:
    """``rows`` as JSON can carry it, for the confined child: {"rows": [[line, cells], ...]} or
    {"error": [line, reason]}; a date or time cell as its ISO text."""
    try:
        return {"rows": [[line, [_plain(cell) for cell in cells]] for line, cells in rows(data, **limits)]}
    except SheetError as refused:
        return {"error": [refused.line, refused.reason]}


def _plain(cell):
    if isinstance(cell, datetime.date | datetime.time):
        return cell.isoformat()
    if isinstance(cell, datetime.timedelta):
        return str(cell)
    return cell
