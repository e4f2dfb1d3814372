"""Any bytes give the readers either a parsed table or their own error."""

from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from calibration.reduction import (
    Calibrator,
    CalibratorError,
    RTable,
    RTableError,
    read_calibrator,
    read_rtable,
    reduce_plate,
)

SEED = Path(__file__).resolve().parents[2] / "calibration" / "demo" / "seed-plate-1A"
CALIBRATOR = read_calibrator(SEED / "calibrator.csv")
SEED_LINES = (SEED / "I-II.csv").read_text().splitlines()
CALIBRATOR_LINES = (SEED / "calibrator.csv").read_text().splitlines()

cell = st.one_of(
    st.sampled_from(["I", "II", "III", "V", "", " ", "45", "7.5", "nan", "-inf", "1e400", "0", "-3", "1,5",
                     "bank", "beta_deg", "r_mm", '"', "\ufeff", "20.168", "153.690", "\x00"]),
    st.text(max_size=8),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
)


def mutated(lines, draw):
    """The seed file with lines replaced, deleted, duplicated or made of random cells."""
    lines = list(lines)
    for _ in range(draw(st.integers(0, 4))):
        i = draw(st.integers(0, len(lines) - 1)) if lines else 0
        action = draw(st.sampled_from(["replace", "delete", "duplicate", "insert"]))
        separator = draw(st.sampled_from([",", ";"]))
        new = separator.join(draw(st.lists(cell, max_size=5)))
        if action == "replace" and lines:
            lines[i] = new
        elif action == "delete" and lines:
            del lines[i]
        elif action == "duplicate" and lines:
            lines.insert(i, lines[i])
        else:
            lines.insert(i, new)
    return ("\n".join(lines) + draw(st.sampled_from(["", "\n", "\r\n"]))).encode("utf-8", "surrogatepass")


@st.composite
def rtable_bytes(draw):
    return mutated(SEED_LINES, draw)


@st.composite
def calibrator_bytes(draw):
    return mutated(CALIBRATOR_LINES, draw)


def zip_like(data: bytes) -> bytes:
    return b"PK\x03\x04" + data


common = settings(suppress_health_check=[HealthCheck.too_slow], deadline=None)


@common
@given(st.one_of(st.binary(max_size=600), st.binary(max_size=300).map(zip_like), rtable_bytes()))
def test_read_rtable_parses_or_raises_its_own_error(data):
    try:
        table = read_rtable(data, CALIBRATOR, name="fuzz.csv")
    except RTableError as error:
        assert error.source == "fuzz.csv"
        assert error.line is None or error.line >= 1
        assert str(error).startswith("fuzz.csv:")
        return
    assert isinstance(table, RTable)
    assert len(table.r_first_mm) == len(table.r_second_mm) == len(table.beta_nominal_deg) >= 1
    assert all(r > 0 for r in table.r_first_mm + table.r_second_mm)
    # a table that reads reduces or is refused with the reader's own error
    try:
        reduce_plate(CALIBRATOR, [table, read_rtable(SEED / "III-IV.csv", CALIBRATOR)])
    except RTableError:
        pass


@common
@given(st.one_of(st.binary(max_size=600), st.binary(max_size=300).map(zip_like), calibrator_bytes()))
def test_read_calibrator_parses_or_raises_its_own_error(data):
    try:
        calibrator = read_calibrator(data, name="fuzz-calibrator.csv")
    except CalibratorError as error:
        assert str(error).startswith("fuzz-calibrator.csv:")
        return
    assert isinstance(calibrator, Calibrator)
    assert len(calibrator.diameters) >= 2
