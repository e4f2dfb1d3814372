"""The swap detector's rule, each part held by a test that fails when it is broken (the mutants of
calibration/reduction/plate.py ``swapped_angles`` and readers.py ``_check_focal_spread`` that the other tests
let through: scripts/mutate.py).

The rule (plate.py): a row is named when its half difference h departs from c t^2 (c the median of the other
angles' h / t^2) by more than SWAP_MIN_DEPARTURE_MM and fits -c t^2 four times better; never with fewer than
three angles. Given here with t = 1 where only the rule's comparisons are at stake (numbers exact in binary)."""

import numpy as np
import pytest

from calibration.reduction import RTableError, read_calibrator, read_rtable
from calibration.reduction.plate import swapped_angles
from tests.factories import SEED

BETA = np.array([7.5, 15.0, 22.5, 30.0])


def named(h, t=None, beta=BETA):
    h = np.asarray(h, dtype=float)
    return swapped_angles(h, np.ones(len(h)) if t is None else np.asarray(t), beta[:len(h)])


def test_three_angles_are_enough_and_two_are_not():
    assert named([0.6, -0.375, -0.375]) == [7.5]
    assert named([0.6, -0.375]) == []  # no consensus of the others to hold a row against


def test_a_departure_of_exactly_the_minimum_is_not_named():
    # c of the others -0.02 mm; the row's h +0.02: it departs by 0.04 mm exactly and fits -c t^2 perfectly
    assert named([0.02, -0.02, -0.02, -0.02]) == []
    assert named([0.03, -0.02, -0.02, -0.02]) == [7.5]


@pytest.mark.parametrize(("ratio", "found"), [(0.22, [7.5]), (0.25, []), (0.3, [])])
def test_the_swapped_reading_must_fit_four_times_better(ratio, found):
    """c of the others -0.375: a row of h = 0.375 (1 + r) / (1 - r) departs by d and fits -c by r d."""
    h = 0.375 * (1 + ratio) / (1 - ratio)
    assert named([h, -0.375, -0.375, -0.375]) == found


def test_the_tipping_grows_as_t_squared():
    """A tipping of c = 0.2 mm at every angle of a real table (t = tan beta): h = c t^2 is no swap at any angle;
    one row of the opposite sign is named, and only that one."""
    t = np.tan(np.radians(BETA))
    assert named(0.2 * t**2, t) == []
    h = 0.2 * t**2
    h[3] = -h[3]
    assert named(h, t) == [30.0]


def focal_error(edit: dict[int, str]) -> str:
    calibrator = read_calibrator(SEED / "calibrator.csv")
    lines = (SEED / "I-II.csv").read_text().splitlines()
    for number, row in edit.items():
        lines[number - 1] = row
    with pytest.raises(RTableError) as error:
        read_rtable("\n".join(lines).encode(), calibrator, name="I-II.csv")
    return str(error.value)


def test_an_r_far_below_the_others_is_named_with_its_focal_length():
    """An r typed in centimetres: its focal length is 90 % below the table's median, and that row is named."""
    said = focal_error({7: "I,7.5,2.0168"})
    assert "r_mm 2.0168 of bank I at 7.5 degrees implies a focal length of" in said
    assert "90% from the table's median" in said and said.startswith("I-II.csv:7:")
