"""A pair of opposite images whose r changed places (issue #22, 5): the banks swapped in one row of an
r-table. Found on the seed plate and on simulated plates with known truth; never on a plate without a swap."""

import dataclasses

import numpy as np

from calibration.reduction import read_rtable, reduce_plate
from calibration.reduction.plate import SWAP_MIN_DEPARTURE_MM
from tests.factories import SEED
from tests.reduction.forward_model import CalibrationSetup, polynomial_lens


def swap(table, beta_deg):
    j = list(table.beta_nominal_deg).index(beta_deg)
    first, second = list(table.r_first_mm), list(table.r_second_mm)
    first[j], second[j] = second[j], first[j]
    return dataclasses.replace(table, r_first_mm=tuple(first), r_second_mm=tuple(second))


def test_the_seed_plates_banks_swapped_at_30_degrees_are_named(seed_calibrator):
    tables = [read_rtable(SEED / name, seed_calibrator) for name in ("I-II.csv", "III-IV.csv")]
    clean = reduce_plate(seed_calibrator, tables)
    assert [d.swapped_beta_deg for d in clean.diameters] == [[], []]
    swapped = reduce_plate(seed_calibrator, [swap(tables[0], 30.0), tables[1]])
    assert [d.swapped_beta_deg for d in swapped.diameters] == [[30.0], []]  # the right row, no other
    assert round(clean.epsilon_deg, 4) == 0.2549 and round(swapped.epsilon_deg, 4) == 0.1265  # what it costs
    assert swapped.to_dict()["diameters"][0]["swapped_beta_deg"] == [30.0]


def test_simulated_plates_show_no_swap_unless_one_is_made_and_then_its_angle(seed_calibrator):
    """300 noisy plates (u(r) 2 um, random lenses, tips up to 0.5 degrees): no swap is named on any; with one
    row swapped, it is named wherever the swap changes the half difference by more than the threshold."""
    rng = np.random.default_rng(20261218)
    false, found, missed = 0, 0, 0
    for _ in range(300):
        camera = CalibrationSetup(rng.uniform(150.0, 155.0), polynomial_lens(
            rng.uniform(-8e-4, 8e-4), rng.uniform(-4e-4, 4e-4), rng.uniform(-4e-5, 4e-5)),
            tip_deg=rng.uniform(0.0, 0.5), tip_azimuth_deg=rng.uniform(0, 360))
        tables = camera.expose(seed_calibrator, 0.0, noise_mm=0.002, rng=rng)
        clean = reduce_plate(seed_calibrator, tables)
        false += sum(len(d.swapped_beta_deg) for d in clean.diameters)
        which = int(rng.integers(len(tables)))
        beta = float(rng.choice(tables[which].beta_nominal_deg))
        diameter = clean.diameters[which]
        j = list(diameter.beta_nominal_deg).index(beta)
        moved = 2 * abs(diameter.half_difference_mm[j])  # what the swap does to h
        altered = list(tables)
        altered[which] = swap(tables[which], beta)
        named = reduce_plate(seed_calibrator, altered).diameters[which].swapped_beta_deg
        if moved > 2 * SWAP_MIN_DEPARTURE_MM:
            found += named == [beta]
            missed += named != [beta]
    assert false == 0
    assert found > 100 and missed == 0, (found, missed)
