"""The coverage statements of every certified quantity, exactly: k is Student's t quantile at the effective
degrees of freedom (1.960 for infinitely many), U = k u, the 95 % interval is value +/- U, a scaled quantity keeps
its degrees of freedom, and a 2-D region is its covariance ellipse scaled by Hotelling's factor (chi2's for
infinitely many), with its semi-axes, direction and correlation."""

import math

import numpy as np
import pytest
from scipy import stats

from calibration.reduction.adjustment.quantities import COVERAGE_PROBABILITY, Quantity, coverage_factor, region_95


@pytest.mark.parametrize("dof", [1.0, 4.5, 10.0, 38.2, 1e6])
def test_k_is_students_quantile_at_the_effective_degrees_of_freedom(dof):
    assert coverage_factor(dof) == pytest.approx(stats.t.ppf(0.975, dof), rel=1e-12)


@pytest.mark.parametrize("dof", [None, math.inf])
def test_k_for_infinitely_many_degrees_of_freedom_is_the_normal_quantile(dof):
    assert coverage_factor(dof) == pytest.approx(1.959963984540054, rel=1e-12)


def test_a_quantity_states_k_u_its_interval_and_keeps_its_dof_when_scaled():
    q = Quantity(153.2854, 0.0021, 12.0)
    k = stats.t.ppf(0.975, 12.0)
    assert q.coverage_factor == pytest.approx(k, rel=1e-12)
    assert q.expanded_uncertainty == pytest.approx(k * 0.0021, rel=1e-12)
    low, high = q.interval_95
    assert (low, high) == pytest.approx((153.2854 - k * 0.0021, 153.2854 + k * 0.0021), rel=1e-15)
    scaled = q.scaled(-1000.0)
    assert (scaled.value, scaled.standard_uncertainty, scaled.effective_dof) == pytest.approx((-153285.4, 2.1, 12.0))
    document = q.to_dict()
    assert document.pop("interval_95") == pytest.approx([153.2854 - k * 0.0021, 153.2854 + k * 0.0021], rel=1e-15)
    assert document == pytest.approx({
        "value": 153.2854, "standard_uncertainty": 0.0021, "coverage_factor": k, "effective_dof": 12.0,
        "expanded_uncertainty": k * 0.0021, "coverage_probability": 0.95}, rel=1e-12)
    assert COVERAGE_PROBABILITY == 0.95


@pytest.mark.parametrize(("dof", "factor"), [(None, math.sqrt(stats.chi2.ppf(0.95, 2))),
                                             (8.0, math.sqrt(2 * stats.f.ppf(0.95, 2, 8.0)))])
def test_a_2d_region_is_the_covariance_ellipse_scaled_by_its_factor(dof, factor):
    angle = math.radians(30.0)
    rotation = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    covariance = rotation @ np.diag([9e-6, 1e-6]) @ rotation.T  # sigma 3 um along 30 degrees, 1 um across
    region = region_95(covariance, dof)
    assert region["factor"] == pytest.approx(factor, rel=1e-12)
    assert region["semi_axes_mm"] == pytest.approx([factor * 3e-3, factor * 1e-3], rel=1e-9)
    assert region["orientation_deg"] == pytest.approx(30.0, abs=1e-9)
    assert region["coverage_probability"] == 0.95
    assert region["correlation"] == pytest.approx(covariance[0, 1] / math.sqrt(covariance[0, 0] * covariance[1, 1]))
    assert region["correlation"] > 0.5


def test_a_region_along_minus_30_degrees_points_there():
    angle = math.radians(-30.0)
    rotation = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    region = region_95(rotation @ np.diag([4e-6, 1e-6]) @ rotation.T, None)
    assert region["orientation_deg"] == pytest.approx(150.0, abs=1e-9) and region["correlation"] < 0


@pytest.mark.parametrize("variances", [(0.0, 1e-6), (1e-6, 0.0), (0.0, 0.0)])
def test_a_region_with_a_coordinate_held_fixed_states_no_correlation(variances):
    """A coordinate without variance (held fixed by the adjustment) correlates with nothing: 0, not 0/0."""
    region = region_95(np.diag(variances), None)
    assert region["correlation"] == 0.0
    assert sorted(region["semi_axes_mm"]) == pytest.approx(sorted(math.sqrt(stats.chi2.ppf(0.95, 2) * v)
                                                                  for v in variances))


def test_a_region_of_two_fully_correlated_coordinates_is_a_line_not_an_error():
    """Rounding makes the smaller eigenvalue of this rank-1 covariance -4e-22: the region is a segment (its
    minor semi-axis 0), not the square root of a negative number."""
    covariance = np.array([[9e-6, 6e-6], [6e-6, 4e-6]])
    region = region_95(covariance, None)
    assert region["semi_axes_mm"] == pytest.approx([math.sqrt(stats.chi2.ppf(0.95, 2) * 13e-6), 0.0], abs=1e-12)
    assert region["correlation"] == pytest.approx(1.0)
