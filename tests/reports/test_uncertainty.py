"""The Monte Carlo uncertainty against linear propagation through the EFL formula (eq 9)."""

import math

import pytest

from calibration.reduction import monte_carlo

U_R_MM = 0.002
U_BETA_DEG = 1.0 / 3600


def linear_u_efl(calibrator, table):
    """u(EFL) from EFL = (r_a + r_b) / (tan a + tan b), first-order in r_a, r_b, a and b."""
    first, second = (calibrator.bank(b) for b in table.banks)
    beta0 = table.beta_nominal_deg[0]
    ta = math.tan(math.radians(first.calibrated_angle_deg(beta0)))
    tb = math.tan(math.radians(second.calibrated_angle_deg(beta0)))
    total = ta + tb
    efl = (table.r_first_mm[0] + table.r_second_mm[0]) / total
    u_angle = math.radians(U_BETA_DEG)
    return math.sqrt(2 * U_R_MM**2 / total**2 + (efl / total) ** 2 * ((1 + ta**2) ** 2 + (1 + tb**2) ** 2) * u_angle**2)


def test_monte_carlo_efl_agrees_with_linear_propagation(seed_calibrator, seed_rtables):
    result = monte_carlo(seed_calibrator, seed_rtables, u_r_mm=U_R_MM, u_beta_deg=U_BETA_DEG, draws=2000)
    for u_mc, table in zip(result.efl_per_diameter_mm, seed_rtables):
        assert u_mc == pytest.approx(linear_u_efl(seed_calibrator, table), rel=0.10)
    # the plate's EFL is the mean of two independent diameters
    expected = math.hypot(*(linear_u_efl(seed_calibrator, t) for t in seed_rtables)) / 2
    assert result.standard["efl_mm"] == pytest.approx(expected, rel=0.10)


def test_monte_carlo_is_repeatable_and_scales_with_the_input(seed_calibrator, seed_rtables):
    a = monte_carlo(seed_calibrator, seed_rtables, u_r_mm=U_R_MM, u_beta_deg=0.0, draws=300, seed=5)
    b = monte_carlo(seed_calibrator, seed_rtables, u_r_mm=U_R_MM, u_beta_deg=0.0, draws=300, seed=5)
    c = monte_carlo(seed_calibrator, seed_rtables, u_r_mm=2 * U_R_MM, u_beta_deg=0.0, draws=300, seed=5)
    assert a.standard == b.standard
    # with the angles fixed, EFL and d are linear in r: doubling u(r) doubles their uncertainty
    for key in ("efl_mm", "point_of_symmetry_x_mm", "point_of_symmetry_y_mm"):
        assert c.standard[key] == pytest.approx(2 * a.standard[key], rel=1e-6), key
