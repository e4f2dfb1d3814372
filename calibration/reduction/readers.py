"""Readers for the calibrator file and for r-tables (METHOD.md, "File formats").

Both readers take a path or the bytes of an upload, accept CSV (comma, or
semicolon with decimal commas; a UTF-8 byte-order mark tolerated) and .xlsx
(first sheet), and check everything that can be checked before a reduction.
Every rejection is a :class:`CalibratorError` or :class:`RTableError` naming
the file, the line and the reason; no other exception leaves this module for
any input.
"""

import csv
import io
import math
import os
import re
import statistics
import zipfile

from . import sheet
from .errors import CalibratorError, FiducialError, ReductionInputError, RTableError
from .fiducials import CENTRAL, HEADER, POINT_NAMES, FiducialFile, check_marks
from .inputs import Bank, Calibrator, Collimator, RTable

MAX_FILE_BYTES = 1024 * 1024
MAX_FILES_PER_UPLOAD = 20  # files of one upload: the page and the API refuse more (one declaration, #32)
MAX_ROWS = 10_000
MAX_BANK_NAME = 10  # the width of the bank columns in the database
_BANK_NAME = re.compile(r"[A-Za-z0-9]+")
# A spreadsheet r-table has three or four columns; more are never read.
MAX_COLUMNS = 16
# An r-table workbook unpacks to about 10 KiB in about ten parts.
MAX_XLSX_UNCOMPRESSED = 2 * 1024 * 1024
MAX_XLSX_MEMBERS = 64
# openpyxl parses some parts whole before it reads a row (no deadline reaches them), and finds them by the
# workbook's relationships, whatever their names (shared strings in xl/strs.xml are read as such): every
# part is capped by itself. An r-table's parts take a few KiB each (20,000 cell formats took 0.6 s, and a
# slower server 5 s, in 1.3 MB of styles).
MAX_XLSX_PART_BYTES = 256 * 1024
# The time one workbook may take to read, whatever it holds (an r-table takes milliseconds).
MAX_READ_SECONDS = 5.0

# A calibrated angle further than this from its nominal angle is a typing
# error, not a calibration: real collimators sit within a few arc-minutes.
MAX_CALIBRATION_OFFSET_DEG = 1.0
# Opposite banks are set 180 degrees apart on the calibrator; a degree of
# slack allows for azimuths given as measured rather than nominal.
OPPOSITE_TOLERANCE_DEG = 1.0
# Two diameters closer than this cannot fix the tipping vector (step 7).
MIN_DIAMETER_SEPARATION_DEG = 10.0
# Step "r implies a focal length more than 5 % from the others": swapped
# banks or a value in the wrong unit, never a lens.
MAX_FOCAL_SPREAD = 0.05

_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?")
_LONG_RTABLE = ("bank", "beta_deg", "r_mm")
_CALIBRATOR = ("bank", "azimuth_deg", "beta_nominal_deg", "beta_deg")


def read_calibrator(source, *, name: str | None = None) -> Calibrator:
    """Read a calibrator file: one row per collimator.

    Parameters
    ----------
    source : str, os.PathLike or bytes
        A path, or the bytes of an uploaded file.
    name : str, optional
        The file name to use in messages (default: the path, or "calibrator").

    Returns
    -------
    Calibrator
        Banks in file order, each with its azimuth and collimators sorted by
        nominal angle, and the diameters formed by opposite banks.

    Raises
    ------
    CalibratorError
        For any file that is not a calibrator as METHOD.md describes it
        (columns ``bank,azimuth_deg,beta_nominal_deg,beta_deg``).
    """
    name, data = _load(source, name, "calibrator", CalibratorError)
    rows = _tabular_rows(name, data, CalibratorError)
    header_line, header = rows[0]
    columns = _columns(name, header_line, header, _CALIBRATOR, CalibratorError)

    azimuths, collimators = _calibrator_rows(name, rows[1:], columns)
    if not azimuths:
        raise CalibratorError(name, header_line, "no collimators: the file has a header but no rows")
    banks = tuple(
        Bank(
            name=bank,
            azimuth_deg=azimuths[bank][0],
            collimators=tuple(
                Collimator(beta_nominal_deg=nominal, beta_deg=beta)
                for nominal, (beta, _) in sorted(collimators[bank].items())
            ),
        )
        for bank in azimuths
    )
    diameters = _pair_diameters(name, header_line, banks, {b: line for b, (_, line) in azimuths.items()})
    return Calibrator(banks=banks, diameters=diameters, source=name)


def _calibrator_rows(name, rows, columns):
    """The collimators of a calibrator file's data rows, each checked: every bank's azimuth and the line
    that first gives it, and every bank's calibrated angle and line by nominal angle."""
    azimuths: dict[str, tuple[float, int]] = {}
    collimators: dict[str, dict[float, tuple[float, int]]] = {}
    for line, cells in rows:
        values = _cells_by_column(name, line, cells, columns, CalibratorError)
        bank = _bank_name(name, line, values["bank"], CalibratorError)
        azimuth = _number(name, line, "azimuth_deg", values["azimuth_deg"], CalibratorError, positive=False)
        nominal = _angle(name, line, "beta_nominal_deg", values["beta_nominal_deg"], CalibratorError)
        beta = _angle(name, line, "beta_deg", values["beta_deg"], CalibratorError)
        if not 0.0 <= azimuth < 360.0:
            raise CalibratorError(name, line, f"azimuth_deg {azimuth:g} is outside 0 to 360 degrees")
        if abs(beta - nominal) > MAX_CALIBRATION_OFFSET_DEG:
            raise CalibratorError(
                name, line,
                f"beta_deg {beta:g} is {abs(beta - nominal):.3g} degrees from its nominal angle {nominal:g}; "
                f"a calibrated angle lies within {MAX_CALIBRATION_OFFSET_DEG:g} degree of it",
            )
        if bank in azimuths and not math.isclose(azimuths[bank][0], azimuth, abs_tol=1e-9):
            first_azimuth, first_line = azimuths[bank]
            raise CalibratorError(
                name, line, f"bank {bank} has azimuth_deg {azimuth:g} here but {first_azimuth:g} on line {first_line}"
            )
        azimuths.setdefault(bank, (azimuth, line))
        bank_collimators = collimators.setdefault(bank, {})
        if nominal in bank_collimators:
            raise CalibratorError(
                name, line, f"bank {bank} at {nominal:g} degrees repeats line {bank_collimators[nominal][1]}"
            )
        bank_collimators[nominal] = (beta, line)
    return azimuths, collimators


def read_rtable(source, calibrator: Calibrator, *, name: str | None = None) -> RTable:
    """Read the r-table of one diameter of a plate.

    Parameters
    ----------
    source : str, os.PathLike or bytes
        A path, or the bytes of an uploaded file.
    calibrator : Calibrator
        The calibrator the plate was exposed on; it names the banks, pairs
        them into diameters and holds the nominal angles.
    name : str, optional
        The file name to use in messages (default: the path, or "r-table").

    Returns
    -------
    RTable
        Both banks of the diameter (first side first, as the calibrator
        orders them), r in mm at ascending nominal angles.

    Raises
    ------
    RTableError
        For any file that is not an r-table of one diameter of ``calibrator``:
        unreadable bytes, bad columns, bad values, repeated or missing rows,
        r not increasing with beta, or an r whose focal length is more than
        5 % from the rest of the table.
    """
    name, data = _load(source, name, "r-table", RTableError)
    return _rtable_from_rows(name, _tabular_rows(name, data, RTableError), calibrator)


def _rtable_from_rows(name, rows, calibrator) -> RTable:
    header_line, header = rows[0]
    # (line, bank, nominal angle, cell with r)
    entries = list(_rtable_entries(name, rows, calibrator))

    seen: dict[tuple[str, float], int] = {}
    bank_order: list[str] = []
    r_by_key: dict[tuple[str, float], float] = {}
    for line, bank, nominal, r_cell in entries:
        r_mm = _number(name, line, "r_mm", r_cell, RTableError)
        if calibrator.bank(bank).calibrated_angle_deg(nominal) is None:
            angles = ", ".join(f"{c.beta_nominal_deg:g}" for c in calibrator.bank(bank).collimators)
            raise RTableError(
                name, line, f"bank {bank} of the calibrator has no collimator at {nominal:g} degrees (it has {angles})"
            )
        if (bank, nominal) in seen:
            raise RTableError(name, line, f"bank {bank} at {nominal:g} degrees repeats line {seen[bank, nominal]}")
        seen[bank, nominal] = line
        r_by_key[bank, nominal] = r_mm
        if bank not in bank_order:
            if len(bank_order) == 2:
                raise RTableError(
                    name, line,
                    f"a third bank {bank} after {bank_order[0]} and {bank_order[1]}; "
                    "an r-table holds the two banks of one diameter",
                )
            bank_order.append(bank)
            if len(bank_order) == 2 and calibrator.diameter_of(bank_order) is None:
                raise RTableError(
                    name, line,
                    f"banks {bank_order[0]} and {bank_order[1]} are not one diameter of the calibrator "
                    f"(its diameters are {_diameter_names(calibrator)})",
                )

    if not bank_order:
        raise RTableError(name, header_line, "no measurements: the file has a header but no rows")
    if len(bank_order) == 1:
        raise RTableError(
            name, header_line,
            f"only bank {bank_order[0]}; an r-table holds both banks of a diameter ({_diameter_names(calibrator)})",
        )
    first, second = calibrator.diameter_of(bank_order)
    _check_same_angles(name, seen, first, second)

    angles = sorted(nominal for bank, nominal in seen if bank == first)
    for bank in (first, second):
        _check_increasing(name, bank, angles, r_by_key, seen)
    _check_focal_spread(name, calibrator, (first, second), angles, r_by_key, seen)

    return RTable(
        source=name,
        banks=(first, second),
        beta_nominal_deg=tuple(angles),
        r_first_mm=tuple(r_by_key[first, a] for a in angles),
        r_second_mm=tuple(r_by_key[second, a] for a in angles),
        lines_first=tuple(seen[first, a] for a in angles),
        lines_second=tuple(seen[second, a] for a in angles),
        header_line=header_line,
    )


def read_fiducials(source, *, name: str | None = None) -> FiducialFile:
    """Read the fiducial file of one plate: ``point,x_mm,y_mm``, one line per point.

    Points are the collimation marks A, B, C and D (all four needed), optionally
    the corner marks 1 to 8 and ``central`` (the central image as pointed for
    the r-tables); coordinates in mm on the comparator, any sign.

    Raises
    ------
    FiducialError
        Unreadable bytes, bad columns or values, an unknown or repeated point,
        a missing collimation mark, lines A-B and C-D far from square, or a
        central image far from the fiducial centre.
    """
    name, data = _load(source, name, "fiducial file", FiducialError)
    return _fiducials_from_rows(name, _tabular_rows(name, data, FiducialError))


def _fiducials_from_rows(name, rows) -> FiducialFile:
    header_line, header = rows[0]
    columns = _columns(name, header_line, header, HEADER, FiducialError)
    points, seen = [], {}
    for line, cells in rows[1:]:
        values = _cells_by_column(name, line, cells, columns, FiducialError)
        point = _point_name(name, line, values["point"])
        if point in seen:
            raise FiducialError(name, line, f"point {point} repeats line {seen[point]}")
        seen[point] = line
        x = _number(name, line, "x_mm", values["x_mm"], FiducialError, positive=False)
        y = _number(name, line, "y_mm", values["y_mm"], FiducialError, positive=False)
        points.append((point, x, y, line))
    if not points:
        raise FiducialError(name, header_line, "no points: the file has a header but no rows")
    fiducials = FiducialFile(source=name, points=tuple(points), header_line=header_line)
    check_marks(fiducials)
    return fiducials


def read_plate_file(source, calibrator: Calibrator, *, name: str | None = None) -> RTable | FiducialFile:
    """One of a plate's files, read once: its fiducial file when its header is ``point,x_mm,y_mm``
    (``read_fiducials``), else an r-table (``read_rtable``); the errors are theirs."""
    name, data = _load(source, name, "r-table", RTableError)
    try:
        rows = _tabular_rows(name, data, FiducialError)
    except ReductionInputError as error:  # unreadable as a table at all: the r-table reader's words
        raise RTableError(error.source, error.line, error.reason) from None
    if _is_fiducial_header(rows[0][1]):
        return _fiducials_from_rows(name, rows)
    return _rtable_from_rows(name, rows, calibrator)


def is_fiducial_file(data: bytes) -> bool:
    """Whether an uploaded file is a fiducial file (its header is ``point,x_mm,y_mm``), not an r-table.
    A file that cannot be read at all is not: the r-table reader then says why."""
    try:
        return _is_fiducial_header(_tabular_rows("file", data, FiducialError)[0][1])
    except ReductionInputError:
        return False


def _is_fiducial_header(header) -> bool:
    return sorted(_header_cell(cell).lower() for cell in header) == sorted(HEADER)


def _point_name(name, line, cell) -> str:
    text = "" if cell is None else str(cell).strip()
    if isinstance(cell, float) and cell.is_integer():  # a spreadsheet's 3 arrives as 3.0
        text = str(int(cell))
    canonical = CENTRAL if text.lower() == CENTRAL else text.upper()
    if canonical not in POINT_NAMES:
        shown = text if len(text) <= 20 else text[:20] + "…"
        raise FiducialError(name, line, f"unknown point {shown!r}; expected A, B, C, D (collimation marks), "
                                        "1 to 8 (corner marks) or central")
    return canonical


# --- r-table layouts -------------------------------------------------------


def _rtable_entries(name, rows, calibrator):
    """Yield (line, bank, nominal angle, r cell) from the long or wide layout."""
    header_line, header = rows[0]
    lowered = [_header_cell(cell).lower() for cell in header]
    if "bank" in lowered:
        columns = _columns(name, header_line, header, _LONG_RTABLE, RTableError)
        for line, cells in rows[1:]:
            values = _cells_by_column(name, line, cells, columns, RTableError)
            bank = _known_bank(name, line, values["bank"], calibrator)
            nominal = _angle(name, line, "beta_deg", values["beta_deg"], RTableError)
            yield line, bank, nominal, values["r_mm"]
        return
    if "beta_deg" not in lowered:
        raise RTableError(name, header_line, f"missing column 'beta_deg'; {_RTABLE_LAYOUTS}")
    columns = _wide_columns(name, header_line, header, calibrator)
    for line, cells in rows[1:]:
        values = _cells_by_column(name, line, cells, columns, RTableError)
        nominal = _angle(name, line, "beta_deg", values["beta_deg"], RTableError)
        for bank in columns:
            if bank != "beta_deg":
                yield line, bank, nominal, values[bank]


_RTABLE_LAYOUTS = "expected the columns bank,beta_deg,r_mm (long layout) or beta_deg and two bank names (wide layout)"


def _wide_columns(name, line, header, calibrator):
    columns = []
    for cell in header:
        text = _header_cell(cell)
        column = "beta_deg" if text.lower() == "beta_deg" else text.upper()
        if column != "beta_deg" and calibrator.bank(column) is None:
            raise RTableError(name, line, f"unknown column '{text}'; {_RTABLE_LAYOUTS}")
        if column in columns:
            raise RTableError(name, line, f"column '{text}' appears twice")
        columns.append(column)
    banks = [c for c in columns if c != "beta_deg"]
    if len(banks) != 2:
        got = ", ".join(banks) or "none"
        raise RTableError(name, line, f"expected two bank columns beside beta_deg, got {got}")
    if calibrator.diameter_of(banks) is None:
        raise RTableError(
            name, line,
            f"banks {banks[0]} and {banks[1]} are not one diameter of the calibrator "
            f"(its diameters are {_diameter_names(calibrator)})",
        )
    return columns


# --- r-table checks --------------------------------------------------------


def _check_same_angles(name, seen, first, second):
    for bank, other in ((first, second), (second, first)):
        for (row_bank, nominal), line in sorted(seen.items(), key=lambda item: item[1]):
            if row_bank == bank and (other, nominal) not in seen:
                raise RTableError(
                    name, line,
                    f"bank {bank} has a row at {nominal:g} degrees but bank {other} has none; "
                    "both banks of a diameter need the same angles",
                )


def _check_increasing(name, bank, angles, r_by_key, lines):
    for lower, upper in zip(angles, angles[1:]):
        if r_by_key[bank, upper] <= r_by_key[bank, lower]:
            raise RTableError(
                name, lines[bank, upper],
                f"r_mm {r_by_key[bank, upper]:g} at {upper:g} degrees is not greater than "
                f"r_mm {r_by_key[bank, lower]:g} at {lower:g} degrees (line {lines[bank, lower]}); "
                f"r must increase with beta along bank {bank}",
            )


def _check_focal_spread(name, calibrator, banks, angles, r_by_key, lines):
    focal = {}
    for bank in banks:
        for nominal in angles:
            beta = math.radians(calibrator.bank(bank).calibrated_angle_deg(nominal))
            focal[bank, nominal] = r_by_key[bank, nominal] / math.tan(beta)
    median = statistics.median(focal.values())
    key, worst = max(focal.items(), key=lambda item: abs(item[1] - median))
    spread = abs(worst - median) / median
    if spread > MAX_FOCAL_SPREAD:
        bank, nominal = key
        raise RTableError(
            name, lines[key],
            f"r_mm {r_by_key[key]:g} of bank {bank} at {nominal:g} degrees implies a focal length of "
            f"{worst:.2f} mm, {spread:.0%} from the table's median {median:.2f} mm "
            "(banks swapped or a value in the wrong unit?)",
        )


# --- cells and columns -----------------------------------------------------


def _columns(name, line, header, expected, error):
    columns = []
    for cell in header:
        text = _header_cell(cell)
        column = text.lower()
        if column not in expected:
            raise error(name, line, f"unknown column '{text}'; expected {','.join(expected)}")
        if column in columns:
            raise error(name, line, f"column '{text}' appears twice")
        columns.append(column)
    for column in expected:
        if column not in columns:
            raise error(name, line, f"missing column '{column}'; expected {','.join(expected)}")
    return columns


def _cells_by_column(name, line, cells, columns, error):
    if len(cells) != len(columns):
        raise error(name, line, f"expected {len(columns)} values ({','.join(columns)}), got {len(cells)}")
    return dict(zip(columns, cells))


def _header_cell(cell) -> str:
    return "" if cell is None else str(cell).strip()


def _bank_name(name, line, cell, error) -> str:
    """A bank's name: letters and digits, at most MAX_BANK_NAME (I, II, ..., A1), upper-cased.
    Names reach figures, pages, certificates and database columns: nothing else gets through."""
    text = "" if cell is None else str(cell).strip()
    if not text:
        raise error(name, line, "bank is empty")
    if len(text) > MAX_BANK_NAME or not _BANK_NAME.fullmatch(text):
        shown = text if len(text) <= 20 else text[:20] + "…"
        raise error(name, line, f"bank {shown!r} is not a bank name: letters A-Z and digits only, "
                                f"at most {MAX_BANK_NAME} (e.g. I, II, III, IV)")
    return text.upper()


def _known_bank(name, line, cell, calibrator) -> str:
    bank = _bank_name(name, line, cell, RTableError)
    if calibrator.bank(bank) is None:
        known = ", ".join(b.name for b in calibrator.banks)
        raise RTableError(name, line, f"unknown bank '{str(cell).strip()}'; the calibrator has banks {known}")
    return bank


def _angle(name, line, column, cell, error) -> float:
    value = _number(name, line, column, cell, error)
    if value >= 90.0:
        raise error(name, line, f"{column} {value:g} is not below 90 degrees")
    return value


def _number(name, line, column, cell, error, *, positive=True) -> float:
    """A finite number from a CSV string or a spreadsheet cell, positive unless told."""
    if isinstance(cell, bool) or not isinstance(cell, (int, float, str)):
        raise error(name, line, f"{column} {_shown(cell)} is not a number")
    if isinstance(cell, str):
        text = cell.strip()
        if not text:
            raise error(name, line, f"{column} is empty")
        lowered = text.lower().lstrip("+-")
        if lowered == "nan":
            raise error(name, line, f"{column} '{text}' is NaN, not a measurement")
        if lowered in ("inf", "infinity"):
            raise error(name, line, f"{column} '{text}' is infinite")
        if not _NUMBER.fullmatch(text):
            raise error(name, line, f"{column} '{text}' is not a number")
        value = float(text)
    else:
        value = float(cell)
        if math.isnan(value):
            raise error(name, line, f"{column} is NaN, not a measurement")
    if math.isinf(value):
        raise error(name, line, f"{column} {_shown(cell)} is infinite")
    if positive and value == 0.0:
        raise error(name, line, f"{column} is zero; it must be positive")
    if positive and value < 0.0:
        raise error(name, line, f"{column} {value:g} is negative; it must be positive")
    return value


def _shown(cell) -> str:
    return f"'{cell}'" if isinstance(cell, str) else repr(cell)


# --- diameters -------------------------------------------------------------


def _pair_diameters(name, header_line, banks, first_lines):
    """Pair each bank with the one opposite it; the first named is the first side."""
    diameters = []
    paired = set()
    for bank in banks:
        if bank.name in paired:
            continue
        opposite = [
            other for other in banks
            if other.name != bank.name and other.name not in paired
            and _angular_distance(other.azimuth_deg, bank.azimuth_deg + 180.0) <= OPPOSITE_TOLERANCE_DEG
        ]
        if not opposite:
            raise CalibratorError(
                name, first_lines[bank.name],
                f"bank {bank.name} (azimuth {bank.azimuth_deg:g}) has no opposite bank "
                f"at azimuth {(bank.azimuth_deg + 180.0) % 360.0:g}",
            )
        diameters.append((bank.name, opposite[0].name))
        paired.update((bank.name, opposite[0].name))
    if len(diameters) < 2:
        raise CalibratorError(
            name, header_line,
            f"only one diameter ({'-'.join(diameters[0])}); the tipping of a plate needs two diameters",
        )
    by_name = {bank.name: bank for bank in banks}
    for i, a in enumerate(diameters):
        for b in diameters[i + 1:]:
            separation = _angular_distance(by_name[a[0]].azimuth_deg, by_name[b[0]].azimuth_deg) % 180.0
            separation = min(separation, 180.0 - separation)
            if separation < MIN_DIAMETER_SEPARATION_DEG:
                raise CalibratorError(
                    name, first_lines[b[0]],
                    f"diameters {'-'.join(a)} and {'-'.join(b)} are only {separation:g} degrees apart; "
                    f"at least {MIN_DIAMETER_SEPARATION_DEG:g} are needed to fix the tipping",
                )
    return tuple(diameters)


def _angular_distance(a_deg, b_deg) -> float:
    difference = (a_deg - b_deg) % 360.0
    return min(difference, 360.0 - difference)


def _diameter_names(calibrator) -> str:
    return ", ".join("-".join(d) for d in calibrator.diameters)


# --- bytes to rows ---------------------------------------------------------


def _load(source, name, default_name, error) -> tuple[str, bytes]:
    """The file's name for messages and its bytes, at most MAX_FILE_BYTES."""
    if isinstance(source, (bytes, bytearray, memoryview)):
        name = name or default_name
        data = bytes(source)
    else:
        name = name or os.fspath(source)
        try:
            with open(source, "rb") as handle:
                data = handle.read(MAX_FILE_BYTES + 1)
        except FileNotFoundError:
            raise error(name, None, "no such file") from None
        except IsADirectoryError:
            raise error(name, None, "is a directory, not a file") from None
        except OSError as exc:
            raise error(name, None, f"cannot be read ({exc.strerror})") from None
    if len(data) > MAX_FILE_BYTES:
        raise error(name, 1, f"file is larger than {MAX_FILE_BYTES // 1024} KiB; an r-table is a few hundred bytes")
    return name, data


def tabular_format(data: bytes) -> str:
    """The format a table file is read as, by its content (never its name): "xlsx" or "csv"."""
    return "xlsx" if data.startswith(b"PK\x03\x04") else "csv"


def _tabular_rows(name, data, error) -> list[tuple[int, list]]:
    """Non-blank rows as (line, cells), trailing empty cells dropped; at least a header."""
    if tabular_format(data) == "xlsx":
        rows = _xlsx_rows(name, data, error)
    elif data.startswith(b"\xd0\xcf\x11\xe0"):
        raise error(name, 1, "an .xls workbook (Excel 97-2003); save it as .xlsx or CSV")
    else:
        rows = _csv_rows(name, data, error)
    if not rows:
        raise error(name, 1, "file is empty")
    return rows


def _csv_rows(name, data, error):
    nul = data.find(b"\x00")
    if nul >= 0:
        line = data.count(b"\n", 0, nul) + 1
        raise error(name, line, "binary data (a NUL byte); expected CSV text or an .xlsx workbook")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise error(name, line, f"not UTF-8 text (byte 0x{data[exc.start]:02x}); save the file as UTF-8 CSV") from None
    first = next((line for line in text.splitlines() if line.strip()), "")
    semicolon = ";" in first
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=";" if semicolon else ",", strict=True)
    rows = []
    while True:
        start = reader.line_num + 1  # a quoted field may span lines: a row is named by its first
        try:
            cells = next(reader)
        except StopIteration:
            break
        except csv.Error as exc:
            raise error(name, start, f"malformed CSV ({exc}); is a quote left open?") from None
        if semicolon:
            # Spreadsheets in many locales write decimal commas beside ';'.
            cells = [cell.replace(",", ".") for cell in cells]
        cells = _trimmed(cells)
        if cells:
            rows.append((start, cells))
        if len(rows) > MAX_ROWS:
            raise error(name, start, f"more than {MAX_ROWS} rows")
    return rows


def _check_xlsx_container(name, data, error):
    """Refuse a workbook whose zip members would cost more than their size to read: the
    uncompressed total is capped before openpyxl sees a byte (a zip bomb, or a 200 KB
    table of shared strings that takes 160 MB to parse)."""
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            members = archive.infolist()
    except (zipfile.BadZipFile, ValueError, OSError) as exc:
        raise error(name, 1, f"not a readable .xlsx workbook ({type(exc).__name__})") from None
    if len(members) > MAX_XLSX_MEMBERS:
        raise error(name, 1, f"the workbook holds {len(members)} parts; an r-table's has about ten "
                             f"(at most {MAX_XLSX_MEMBERS})")
    for member in members:
        if member.file_size > MAX_XLSX_PART_BYTES:
            raise error(name, 1, f"the workbook's {member.filename.rsplit('/', 1)[-1]} unpacks to "
                                 f"{member.file_size // 1024} KiB, more than {MAX_XLSX_PART_BYTES // 1024} KiB (an "
                                 "r-table's parts take a few); save the r-table alone in a new workbook")
    total = sum(member.file_size for member in members)
    if total > MAX_XLSX_UNCOMPRESSED:
        raise error(name, 1, f"the workbook unpacks to {total // 1024} KiB, more than "
                             f"{MAX_XLSX_UNCOMPRESSED // 1024} KiB; save the r-table alone in a new workbook")
    _refuse_formulas(name, data, members, error)


# A formula in a part's XML: <f>1+1</f>, <x:f t="shared" .../>, whatever the cell around it says of itself.
_FORMULA = re.compile(rb"<(?:[\w.-]+:)?f[\s>/]")
# The cell it is in: its reference, quoted either way, if it gives one.
_CELL = re.compile(rb"<(?:[\w.-]+:)?c\b([^>]*)>")
_CELL_REFERENCE = re.compile(rb"""\br\s*=\s*["']([A-Z]{1,3})(\d+)["']""")


def _refuse_formulas(name, data, members, error):
    """A workbook is read for the values it saved; a cell that computes them (or a live HYPERLINK) would be
    kept, as received, beside values the laboratory never checked: refused, naming the cell. Every XML part
    is read (by its content, not its name: a worksheet is found by the workbook's relationships), and any
    element named f, with any prefix, is a formula."""
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        for member in members:
            content = archive.read(member)
            if not content.lstrip(b"\xef\xbb\xbf \t\r\n").startswith(b"<"):
                continue  # not XML: openpyxl parses none of it
            found = _FORMULA.search(content)
            if found is None:
                continue
            cells = list(_CELL.finditer(content, 0, found.start()))
            reference = _CELL_REFERENCE.search(cells[-1].group(1)) if cells else None
            part = member.filename.rsplit("/", 1)[-1]
            sheet = "" if member.filename == "xl/worksheets/sheet1.xml" else f" of {part}"
            if reference:
                column, row = reference.group(1).decode(), int(reference.group(2))
                raise error(name, row, f"cell {column}{row}{sheet} holds a formula; the laboratory reduces the "
                                       "values a file states: save the r-table with values only")
            raise error(name, 1, f"a cell{sheet} holds a formula; the laboratory reduces the values a file "
                                 "states: save the r-table with values only")


def in_process(data: bytes, **limits) -> dict:
    """The workbook's rows read in this process (sheet.rows_or_error)."""
    return sheet.rows_or_error(data, **limits)


# Who reads a workbook's rows once its container passed the caps: in process by default (the command line);
# the web application installs a reader in a confined child process (calibration/apps.py), which answers the
# same JSON or says why it could not.
workbook_reader = in_process


def _xlsx_rows(name, data, error):
    _check_xlsx_container(name, data, error)
    answer = workbook_reader(data, max_columns=MAX_COLUMNS, max_rows=MAX_ROWS, max_seconds=MAX_READ_SECONDS)
    if "error" in answer:
        line, reason = answer["error"]
        raise error(name, line, reason)
    rows = []
    for line, cells in answer["rows"]:
        if cells := _trimmed(cells):
            rows.append((line, cells))
    return rows


def _trimmed(cells: list) -> list:
    """Cells without the empty ones at the end; [] for a blank row."""
    cells = [cell.strip() if isinstance(cell, str) else cell for cell in cells]
    while cells and (cells[-1] is None or cells[-1] == ""):
        cells.pop()
    return cells
