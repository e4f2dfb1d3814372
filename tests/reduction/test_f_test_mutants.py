"""The F test of the 2-theta term, exactly: F = ((chi2_0 - chi2_1) / q) / (chi2_1 / nu_1), nu_1 = n - p_1 - (readings
set aside), its p-value from the F distribution, the noise-free cases, the degrees of freedom that leave no test,
and the chi-squared with readings set aside (the residuals re-solved without them). The models are stand-ins that
carry only what the test reads: their number of observations and of parameters."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import stats

from calibration.reduction.adjustment.selection import MODEL_TEST_LEVEL, _chi2_without, _nested_test


def model(n_obs, size):
    return SimpleNamespace(n_obs=n_obs, size=size)


def solution(chi2, n_rows=None, columns=1):
    """(parameters, residuals, jacobian) whose residuals have ``chi2`` and a jacobian that cannot move them."""
    n_rows = n_rows or 4
    residuals = np.zeros(n_rows)
    residuals[0] = math.sqrt(chi2)
    return None, residuals, np.zeros((n_rows, columns))


def test_the_statistic_its_p_value_and_the_sigmas_are_the_f_tests():
    narrow, wide = model(100, 5), model(100, 7)
    test = _nested_test(narrow, solution(150.0), wide, solution(120.0))
    statistic = (150.0 - 120.0) / 2 / (120.0 / 93)
    assert test["statistic"] == pytest.approx(statistic, rel=1e-14)
    assert test["p_value"] == pytest.approx(stats.f.sf(statistic, 2, 93), rel=1e-12)
    assert test["dof"] == [2, 93] and test["level"] == MODEL_TEST_LEVEL == 0.01
    assert test["rejects_radial"] is (test["p_value"] < 0.01) and test["rejects_radial"]
    assert test["sigma0_radial"] == pytest.approx(math.sqrt(150.0 / 95), rel=1e-14)
    assert test["sigma0_with_asymmetry"] == pytest.approx(math.sqrt(120.0 / 93), rel=1e-14)


def test_a_small_improvement_keeps_the_radial_model_and_a_worse_fit_counts_as_none():
    narrow, wide = model(100, 5), model(100, 7)
    small = _nested_test(narrow, solution(120.4), wide, solution(120.0))
    assert small["statistic"] == pytest.approx(0.2 * 93 / 120.0, rel=1e-14) and not small["rejects_radial"]
    worse = _nested_test(narrow, solution(119.0), wide, solution(120.0))  # rounding: the wider fit no better
    assert worse["statistic"] == 0.0 and worse["p_value"] == 1.0


def test_readings_set_aside_leave_the_degrees_of_freedom_of_both_models():
    narrow, wide = model(100, 5), model(100, 7)
    test = _nested_test(narrow, solution(150.0, 8), wide, solution(120.0, 8), set_aside=(7, 6, 5))
    assert test["dof"] == [2, 90]
    assert test["sigma0_radial"] == pytest.approx(math.sqrt(150.0 / 92), rel=1e-14)
    assert test["statistic"] == pytest.approx(30.0 / 2 / (120.0 / 90), rel=1e-14)


def test_no_degrees_of_freedom_left_is_no_test():
    none_left = _nested_test(model(7, 5), solution(1.0), model(7, 7), solution(0.5))
    assert none_left["statistic"] is None and none_left["p_value"] is None and not none_left["rejects_radial"]
    assert none_left["sigma0_with_asymmetry"] is None and none_left["sigma0_radial"] == pytest.approx(0.5 ** 0.5)
    one_left = _nested_test(model(8, 5), solution(2.0), model(8, 7), solution(0.5))
    assert one_left["sigma0_with_asymmetry"] == pytest.approx(math.sqrt(0.5)) and one_left["dof"] == [2, 1]
    assert one_left["statistic"] == pytest.approx(1.5 / 2 / 0.5) and one_left["p_value"] is not None
    radial_one = _nested_test(model(6, 5), solution(2.0), model(6, 7), solution(0.5))
    assert radial_one["sigma0_radial"] == pytest.approx(math.sqrt(2.0))
    narrow_none = _nested_test(model(5, 5), solution(1.0), model(5, 7), solution(0.5))
    assert narrow_none["sigma0_radial"] is None


def test_noise_free_data_reject_the_radial_model_only_where_it_misses():
    narrow, wide = model(100, 5), model(100, 7)
    misses = _nested_test(narrow, solution(1.0), wide, solution(0.0))
    assert misses["statistic"] is None and misses["p_value"] == 0.0 and misses["rejects_radial"]
    fits = _nested_test(narrow, solution(0.0), wide, solution(0.0))
    assert fits["statistic"] == 0.0 and fits["p_value"] == 1.0 and not fits["rejects_radial"]
    # at the noise-free threshold itself (chi2_1 = 1e-18 n): still noise-free, the radial model's 4 within its own
    many = 10 ** 18
    edge = _nested_test(model(many, 5), solution(4.0), model(many, 7), solution(1.0))
    assert edge["statistic"] == 0.0 and edge["p_value"] == 1.0
    # the radial model's chi2 at its own threshold (1e-12 n) counts as a fit
    trillion = 10 ** 12
    fits_at_edge = _nested_test(model(trillion, 5), solution(1.0), model(trillion, 7), solution(0.0))
    assert fits_at_edge["statistic"] == 0.0 and not fits_at_edge["rejects_radial"]


def test_the_chi_squared_without_readings_is_the_residuals_solved_again_without_them():
    residuals = np.array([1.0, 2.0, 3.0, 10.0])
    jacobian = np.ones((4, 1))  # one parameter that shifts every residual alike: re-solved, their mean goes
    assert _chi2_without(residuals, jacobian, ()) == pytest.approx(residuals @ residuals)
    kept = residuals[:3] - residuals[:3].mean()
    assert _chi2_without(residuals, jacobian, [3]) == pytest.approx(kept @ kept, rel=1e-12)
    tilted = np.column_stack([np.ones(4), np.arange(4.0)])  # two parameters: the three kept lie on a line
    assert _chi2_without(np.array([1.0, 2.0, 3.0, 50.0]), tilted, [3]) == pytest.approx(0.0, abs=1e-20)


def test_a_wider_model_that_cannot_be_solved_leaves_the_radial_model_and_says_why(seed_calibrator, seed_plates,
                                                                                  monkeypatch):
    """The adjustment with the 2-theta term failing (solve's ValueError: it did not converge) is no reason to
    refuse the calibration: the radial model stands, and the selection says why the test was not made."""
    from calibration.reduction import adjust_calibration
    from calibration.reduction.adjustment import selection

    solve = selection.solve
    reason = "the adjustment did not converge: check the plates' orientations and r-tables"

    def wider_fails(model, start):
        if model.asymmetry:
            raise ValueError(reason)
        return solve(model, start)

    radial = adjust_calibration(seed_calibrator, seed_plates, asymmetry="never")
    monkeypatch.setattr(selection, "solve", wider_fails)
    adjustment = adjust_calibration(seed_calibrator, seed_plates)
    assert adjustment.model_selection["test"] == {"note": f"not testable: {reason}"}
    assert not adjustment.asymmetry_used and adjustment.cfl_mm.value == radial.cfl_mm.value
