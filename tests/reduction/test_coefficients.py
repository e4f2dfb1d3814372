"""Distortion as laboratories state it (calibration/reduction/coefficients.py and the adjustment's
``distortion_at_angles`` and ``coefficients``): a published report's values, and the exact forward model."""

import math

import numpy as np
import pytest

from calibration.reduction import adjust_calibration
from calibration.reduction.coefficients import (
    USUAL_FIELD_ANGLES_DEG,
    at_field_angles,
    decentring_mm,
    field_angles,
    radial_distortion_mm,
)
from tests.reduction.forward_model import CalibrationSetup

from .test_adjustment import LENS, NOMINAL, true_field_distortion


def test_a_published_reports_coefficients_reproduce_its_distortion_table():
    """USGS-style coefficients are corrections (hence the minus): f = 153.743 mm, rho = f tan beta."""
    f = 153.743
    correction = (0.2616e-4, -0.2295e-8, 0.1454e-13)
    radial_um = -at_field_angles(correction, f) * 1000
    assert [round(v) for v in radial_um] == [-1, -1, -1, -1, 0, 1]
    rho = f * np.tan(np.radians(USUAL_FIELD_ANGLES_DEG))
    decentring_um = decentring_mm(-0.3015e-7, 0.1668e-7, rho) * 1000
    assert [round(v) for v in decentring_um] == [0, 0, 0, 0, 0, 1]


def test_the_polynomial_is_the_sum_of_its_terms():
    k = (1e-4, -2e-8, 3e-13, -4e-18, 5e-23)
    rho = np.array([0.0, 10.0, 150.0])
    expected = sum(ki * rho ** (2 * i + 1) for i, ki in enumerate(k))
    np.testing.assert_allclose(radial_distortion_mm(k, rho), expected, rtol=1e-14, atol=0)


def test_the_field_angles_stop_at_the_calibrators_largest_angle():
    assert field_angles(USUAL_FIELD_ANGLES_DEG, [7.5, 15.0, 22.5, 30.0, 37.5, 45.0]) == (
        7.5, 15.0, 22.5, 30.0, 35.0, 37.5, 40.0, 45.0)
    assert field_angles((7.5, 35.0, 50.0), [10.0, 20.0, 30.0]) == (7.5, 10.0, 20.0, 30.0)


@pytest.mark.parametrize("tip_deg", [15.5 / 60, 1.0])
def test_noise_free_the_stated_distortion_and_coefficients_are_the_truth(seed_calibrator, tip_deg):
    camera = CalibrationSetup(153.0, LENS, tip_deg=tip_deg, tip_azimuth_deg=320.0, deviation_deg=0.005,
                              deviation_azimuth_deg=40.0)
    plates = [(omega, camera.expose(seed_calibrator, omega)) for omega in (0.0, 180.0)]
    document = adjust_calibration(seed_calibrator, plates).to_dict()
    cfl = camera.true_figures(NOMINAL)["cfl_mm"]
    stated = document["distortion_at_angles"]
    assert [row["beta_deg"] for row in stated] == [7.5, 15.0, 22.5, 30.0, 35.0, 37.5, 40.0, 45.0]
    for row in stated:
        assert row["mm"]["value"] == pytest.approx(true_field_distortion(camera, cfl, row["beta_deg"]), abs=5e-10)
    # The polynomial in rho = CFL tan beta gives the same curve, exactly.
    coefficients = document["coefficients"]
    k = [coefficients[name]["value"] for name in ("K0", "K1", "K2", "K3", "K4")]
    assert k[4] == 0.0 and coefficients["units"]["K1"] == "mm^-2"
    for row in stated:
        rho = cfl * math.tan(math.radians(row["beta_deg"]))
        assert radial_distortion_mm(k, rho) == pytest.approx(row["mm"]["value"], abs=5e-10)
    assert k[0] == pytest.approx(153.0 / cfl - 1.0, abs=1e-12)


def test_the_coefficients_covariance_holds_their_uncertainties(seed_calibrator, seed_rtables):
    document = adjust_calibration(seed_calibrator, [(0.0, seed_rtables), (180.0, seed_rtables)],
                                  u_r_mm=0.011, scale_ppm=5.0, flatness_mm=0.002).to_dict()
    coefficients = document["coefficients"]
    covariance = np.array(coefficients["covariance"])
    assert covariance.shape == (5, 5)
    np.testing.assert_allclose(covariance, covariance.T, rtol=0, atol=0)
    u = np.array([coefficients[name]["standard_uncertainty"] for name in ("K0", "K1", "K2", "K3", "K4")])
    np.testing.assert_allclose(np.sqrt(np.diag(covariance)), u, rtol=1e-9)
    assert np.linalg.eigvalsh(covariance[:4, :4] / np.outer(u[:4], u[:4])).min() > -1e-9  # positive semi-definite
    assert "not determined from radial r-tables" in coefficients["decentring"]
