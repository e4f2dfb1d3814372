"""The choices and stated inputs of one adjustment (``adjust_calibration``'s keywords), checked once."""

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..focal_length import CFL_CRITERIA
from .selection import ASYMMETRY_CHOICES
from .stated import BY_NAME, INPUTS

# The method an evaluation was made with, so that an issued certificate is reproduced by its own: "2.0" grew
# every adjusted input by the Birge ratio (the calibrated angles too), took a decentring bound as uniform on
# its disc and budgeted no spread between plates.
METHODS = ("2.0", "2.1")
METHOD = "2.1"
# The stated standard uncertainties, in the order the document's "inputs" gives them (stated.py declares each).
STATED_UNCERTAINTIES = tuple(spec.name for spec in INPUTS if spec.minimum >= 0 and spec.name != "u_fiducial_mm")
# The largest standard uncertainty of each input that this method can mean (beyond it the adjustment is no longer
# linear, or the input is a typing error): mm, degrees, ppm, degC.
PLAUSIBLE_MAX = {spec.name: spec.maximum for spec in INPUTS if spec.minimum >= 0}
# The range of the temperature and of the expansion that this method takes.
RANGES = {"temperature_c": (-50.0, 100.0), **{spec.name: (spec.minimum, spec.maximum) for spec in INPUTS
                                              if spec.minimum < 0}}


@dataclass(frozen=True)
class Options:
    """The keywords of ``adjust_calibration`` (documented there), refused when made if one is out of place:
    first the choices, then each uncertainty, the temperature and the expansion, then u(r)'s floor."""

    cfl_criterion: str
    fit_min_deg: float
    u_r_mm: float
    u_beta_deg: float
    u_center_mm: float
    scale_ppm: float
    flatness_mm: float
    platen_flatness_mm: float
    u_tip_repeat_deg: float
    temperature_c: float
    u_temperature_c: float
    expansion_ppm_per_k: float
    decentring_mm: float
    asymmetry: str
    field_angles_deg: Sequence[float]
    u_fiducial_mm: float
    method: str

    def __post_init__(self):
        for name, value, choices in (("CFL criterion", self.cfl_criterion, CFL_CRITERIA),
                                     ("asymmetry choice", self.asymmetry, ASYMMETRY_CHOICES),
                                     ("method", self.method, METHODS)):
            if value not in choices:
                raise ValueError(f"unknown {name} {value!r}; expected one of {choices}")
        for name in (*STATED_UNCERTAINTIES, "u_fiducial_mm"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number, not negative; got {value!r}")
            if value > PLAUSIBLE_MAX[name]:
                raise ValueError(f"{name} must be at most {PLAUSIBLE_MAX[name]:g} (a standard uncertainty of this "
                                 f"method); got {value!r}")
        for name, (low, high) in RANGES.items():
            value = getattr(self, name)
            if not (math.isfinite(value) and low <= value <= high):
                raise ValueError(f"{name} must be a number from {low:g} to {high:g}; got {value!r}")
        if self.u_r_mm < BY_NAME["u_r_mm"].minimum:
            floor = f"{BY_NAME['u_r_mm'].minimum:g}".replace("e-0", "e-")  # 1e-6
            raise ValueError(f"u_r_mm must be at least {floor} mm: it weighs every measured r; got {self.u_r_mm!r}")

    @property
    def r_factor(self) -> float:
        """Every r corrected to 20 degC: the plate glass and the comparator's scale expand differently."""
        return 1.0 - self.expansion_ppm_per_k * 1e-6 * (self.temperature_c - 20.0)

    def inputs(self) -> dict:
        """The document's "inputs": the stated uncertainties, the temperature, the expansion, the 2-theta choice."""
        return {**{name: getattr(self, name) for name in STATED_UNCERTAINTIES}, "temperature_c": self.temperature_c,
                "expansion_ppm_per_k": self.expansion_ppm_per_k, "asymmetry": self.asymmetry}
