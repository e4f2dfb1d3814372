"""Systematics common to every plate, plates that disagree, readings gone wrong (#30), against the exact
forward model with known truth and seeded draws."""

import numpy as np
import pytest

from calibration.reduction import adjust_calibration
from tests.reduction.forward_model import CalibrationSetup
from tests.reduction.test_adjustment import (
    CALIBRATIONS,
    COVERAGE_WINDOW,
    LENS,
    NOMINAL,
    READINGS_NAMED,
    Z2_WINDOW,
    coverage,
    simulate,
)


def _line(adjustment, start):
    return next(line for line in adjustment.budget if line.source.startswith(start))


def _plates(camera, calibrator, orientations, domes=None, rng=None, noise_mm=0.0):
    domes = domes or [0.0] * len(orientations)
    return [(omega, camera.expose(calibrator, omega, dome_mm=dome, noise_mm=noise_mm, rng=rng))
            for omega, dome in zip(orientations, domes)]


def test_a_dome_common_to_every_plate_reaches_the_cfl_whatever_the_number_of_plates(seed_calibrator):
    """One dome for every plate is one parameter: its share of u(CFL) does not fall as plates are added,
    while each plate's own dome averages out."""
    camera = CalibrationSetup(153.0, LENS, tip_deg=15.5 / 60, tip_azimuth_deg=320.0, deviation_deg=0.005)
    shares = {}
    for orientations in ((0.0, 180.0), (0.0, 90.0, 180.0, 270.0)):
        adjustment = adjust_calibration(seed_calibrator, _plates(camera, seed_calibrator, orientations),
                                        flatness_mm=0.005, platen_flatness_mm=0.005)
        shares[len(orientations)] = (_line(adjustment, "platen flatness").cfl_mm,
                                     _line(adjustment, "plate flatness").cfl_mm)
        assert "common to every plate" in _line(adjustment, "platen flatness").source
    (common_2, own_2), (common_4, own_4) = shares[2], shares[4]
    assert common_2 > 0.002 and common_4 == pytest.approx(common_2, rel=0.05)
    assert own_4 == pytest.approx(own_2 / np.sqrt(2), rel=0.15)


def test_a_common_dome_is_given_back_from_noise_free_plates(seed_calibrator):
    """The same 10 um dome on both plates, declared at 10 um. Its pattern, -h rho^3 / f^3, is K1's: no plate
    can tell it from the lens, so the CFL moves by its effect whether or not it is declared. Declared, the
    interval holds the truth; undeclared, it does not, and nothing else says so."""
    camera = CalibrationSetup(153.0, LENS, tip_deg=15.5 / 60, tip_azimuth_deg=320.0, deviation_deg=0.005)
    truth = camera.true_figures(NOMINAL)
    plates = _plates(camera, seed_calibrator, (0.0, 180.0), domes=[0.010, 0.010])
    declared = adjust_calibration(seed_calibrator, plates, platen_flatness_mm=0.010, asymmetry="never")
    undeclared = adjust_calibration(seed_calibrator, plates, asymmetry="never")
    error_undeclared = undeclared.cfl_mm.value - truth["cfl_mm"]
    error_declared = declared.cfl_mm.value - truth["cfl_mm"]
    assert abs(error_undeclared) > 0.005 and abs(error_undeclared) > undeclared.cfl_mm.expanded_uncertainty
    assert abs(error_declared) < declared.cfl_mm.expanded_uncertainty
    assert _line(declared, "platen flatness").cfl_mm > abs(error_declared) / 2


def test_decentring_at_its_stated_bound_is_covered(seed_calibrator):
    """A decentring exactly at its bound, in a direction drawn at random: the point of symmetry's intervals
    hold the truth in at least 95 % of calibrations (a bound reached in an unknown direction is u = R / sqrt(2)
    per axis; uniform on the disc, R / 2, left them at 83-88 %); the rest as in every case."""
    result = coverage(seed_calibrator, 14, CALIBRATIONS, tip_deg=15.5 / 60, decentring_mm=0.003)
    assert result.pop(READINGS_NAMED) <= 0.05
    for name in ("x", "y", "symmetry x (fiducial)", "symmetry y (fiducial)"):
        assert result.pop(name)[0] >= 0.95, name
    for name, (covered, mean_z, mean_z2) in result.items():
        assert COVERAGE_WINDOW[0] <= covered <= COVERAGE_WINDOW[1], (name, covered)
        assert abs(mean_z) < 0.25, (name, mean_z)
        assert Z2_WINDOW[0] <= mean_z2 <= Z2_WINDOW[1], (name, mean_z2)


BLUNDER_CALIBRATIONS = 200


@pytest.mark.parametrize("orientations", [(0.0, 180.0), (0.0,), (0.0, 90.0)])
def test_a_30_um_blunder_is_named_with_its_file_line_bank_and_angle(seed_calibrator, orientations):
    """One r read 30 um wrong at 15 to 45 degrees, on a plate, diameter and bank drawn at random: the reading
    is named (and no other) in at least 95 % of 200 calibrations, and never taken for the lens's diameters
    differing (an outside tester's case: with one plate, a blunder at 45 degrees made the F test adopt the
    2-theta term, which hid it in 1 of 10 calibrations)."""
    rng = np.random.default_rng(41)
    right = wrong = asymmetric = 0
    for _ in range(BLUNDER_CALIBRATIONS):
        document, truth = simulate(seed_calibrator, rng, tip_deg=15.5 / 60, blunder_mm=0.030,
                                   orientations=orientations)
        asymmetric += document["distortion_model"]["asymmetry_used"]  # the F test's own 1 % false alarms
        blunder = truth["blunder"]
        named = [(item["plate"], item["bank"], item["beta_deg"], item["line"], item["file"])
                 for item in document["outliers"]]
        expected = (blunder["plate"], blunder["bank"], blunder["beta_deg"], blunder["line"], blunder["file"])
        right += named == [expected]
        wrong += any(item != expected for item in named)
        if named == [expected]:
            outlier = document["outliers"][0]
            # the adjustment absorbs much of it (residual = model - measured), Baarda's estimate gives it back,
            # within 4 of its standard deviations u(r) / sqrt(q), q = -residual / error
            assert -0.030 < outlier["residual_mm"] < 0
            q = -outlier["residual_mm"] / outlier["error_mm"]
            assert outlier["error_mm"] == pytest.approx(0.030, abs=4 * 0.002 / np.sqrt(q))
            assert abs(outlier["w"]) > outlier["critical_value"]
    assert right >= 0.95 * BLUNDER_CALIBRATIONS, right
    assert wrong <= 0.05 * BLUNDER_CALIBRATIONS, wrong
    assert asymmetric <= 0.05 * BLUNDER_CALIBRATIONS, asymmetric


def test_plates_that_disagree_budget_their_spread_and_cover_the_truth(seed_calibrator):
    """Plate 2 has a 20 um dome that nobody declared: alone the plates' CFLs differ by some 20 u of their own,
    Cochran's Q says so, the spread is budgeted with 1 degree of freedom and the certified interval holds the
    truth; with the Birge ratio alone it would not."""
    rng = np.random.default_rng(43)
    camera = CalibrationSetup(153.0, LENS, tip_deg=15.5 / 60, tip_azimuth_deg=320.0, deviation_deg=0.005)
    truth = camera.true_figures(NOMINAL)
    plates = _plates(camera, seed_calibrator, (0.0, 180.0), domes=[0.0, 0.020], rng=rng, noise_mm=0.002)
    adjustment = adjust_calibration(seed_calibrator, plates)
    between = adjustment.between_plates
    assert between["disagree"] and between["cfl"]["p_value"] < 1e-6
    alone = [plate.alone for plate in adjustment.plates]
    assert abs(alone[0]["en"]["cfl"]) > 1 and abs(alone[1]["en"]["cfl"]) > 1
    spread = _line(adjustment, "reproducibility between plates")
    assert spread.dof == 1 and spread.cfl_mm > 0.005
    cfl = adjustment.cfl_mm
    assert cfl.effective_dof < 2
    low, high = cfl.interval_95
    assert low <= truth["cfl_mm"] <= high


def test_plates_that_agree_budget_no_spread(seed_calibrator):
    rng = np.random.default_rng(44)
    camera = CalibrationSetup(153.0, LENS, tip_deg=15.5 / 60, tip_azimuth_deg=320.0, deviation_deg=0.005)
    plates = _plates(camera, seed_calibrator, (0.0, 180.0), rng=rng, noise_mm=0.002)
    adjustment = adjust_calibration(seed_calibrator, plates)
    assert not adjustment.between_plates["budgeted"]
    assert not any(line.source.startswith("reproducibility") for line in adjustment.budget)
    assert all(abs(plate.alone["en"]["cfl"]) < 1 for plate in adjustment.plates)
    assert adjustment.outlier_test["statistic"] == "w (Baarda)" and not adjustment.outliers


NOISE_ONLY_CALIBRATIONS = 400


def test_the_f_test_rejects_the_radial_model_of_a_radial_lens_at_its_level(seed_calibrator):
    """#32, 3: the F test's level checked by what it does, not by its constant. A radially symmetric lens
    (each calibration's own), noise only, 400 seeded calibrations of plates at 0 and 180 degrees: the F test at
    the 1 % level adopts the 2-theta term in 0 to 3 % of them (4 expected; more than 12 has a probability
    below 1e-3 if the test holds its level)."""
    rng = np.random.default_rng(2026)
    adopted = sum(simulate(seed_calibrator, rng, tip_deg=15.5 / 60)[0]["distortion_model"]["asymmetry_used"]
                  for _ in range(NOISE_ONLY_CALIBRATIONS))
    assert adopted / NOISE_ONLY_CALIBRATIONS <= 0.03, adopted
