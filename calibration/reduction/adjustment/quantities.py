"""A certified value with its standard uncertainty, its coverage factor and its 95 % region."""

import math
from dataclasses import dataclass

import numpy as np
from scipy import special, stats

COVERAGE_PROBABILITY = 0.95
Z_95 = float(stats.norm.ppf(0.975))  # k for infinite degrees of freedom: 1.960
# The 2-D 95 % region of a normal vector: its covariance ellipse scaled by sqrt(chi2_2(0.95)) = 2.448.
CHI2_2_95 = float(stats.chi2.ppf(COVERAGE_PROBABILITY, 2))


def coverage_factor(effective_dof: float | None) -> float:
    """k for a 95 % interval at ``effective_dof`` (None: infinite)."""
    if effective_dof is None or not math.isfinite(effective_dof):
        return Z_95
    return float(special.stdtrit(effective_dof, 0.5 + COVERAGE_PROBABILITY / 2))  # Student's t quantile


@dataclass(frozen=True)
class Quantity:
    """A certified value with its standard uncertainty and the effective degrees of freedom of that
    uncertainty (None: infinite), from which its coverage factor for 95 % comes."""

    value: float
    standard_uncertainty: float
    effective_dof: float | None = None

    @property
    def coverage_factor(self) -> float:
        return coverage_factor(self.effective_dof)

    @property
    def expanded_uncertainty(self) -> float:
        return self.coverage_factor * self.standard_uncertainty

    @property
    def interval_95(self) -> tuple[float, float]:
        half = self.expanded_uncertainty
        return self.value - half, self.value + half

    def scaled(self, factor: float) -> "Quantity":
        return Quantity(self.value * factor, self.standard_uncertainty * abs(factor), self.effective_dof)

    def to_dict(self) -> dict:
        k = self.coverage_factor
        half = k * self.standard_uncertainty
        return {"value": self.value, "standard_uncertainty": self.standard_uncertainty,
                "coverage_factor": k, "effective_dof": self.effective_dof,
                "expanded_uncertainty": half, "coverage_probability": COVERAGE_PROBABILITY,
                "interval_95": [self.value - half, self.value + half]}


def region_95(covariance: np.ndarray, effective_dof: float | None) -> dict:
    """The 95 % region of a 2-D estimate: an ellipse, its semi-axes (mm) and the major axis's direction
    (degrees counter-clockwise from +x). With finite degrees of freedom the factor is Hotelling's,
    sqrt(2 F(0.95; 2, nu)), else sqrt(chi2_2(0.95))."""
    if effective_dof is None or not math.isfinite(effective_dof):
        factor = math.sqrt(CHI2_2_95)
    else:
        factor = math.sqrt(2 * stats.f.ppf(COVERAGE_PROBABILITY, 2, effective_dof))
    values, vectors = np.linalg.eigh(np.asarray(covariance, dtype=float))
    values = np.clip(values, 0.0, None)
    major = vectors[:, 1]
    return {"semi_axes_mm": [float(factor * math.sqrt(values[1])), float(factor * math.sqrt(values[0]))],
            "orientation_deg": float(math.degrees(math.atan2(major[1], major[0])) % 180.0),
            "factor": factor, "coverage_probability": COVERAGE_PROBABILITY,
            "correlation": float(covariance[0, 1] / math.sqrt(covariance[0, 0] * covariance[1, 1]))
            if covariance[0, 0] > 0 and covariance[1, 1] > 0 else 0.0}
