"""Frozen inputs of a reduction: the calibrator and the r-tables of a plate."""

from dataclasses import dataclass
from functools import cached_property


@dataclass(frozen=True)
class Collimator:
    """One collimator of a bank: its nominal angle names it, its calibrated
    angle is the one the reduction uses."""

    beta_nominal_deg: float
    beta_deg: float


@dataclass(frozen=True)
class Bank:
    """A radial bank of collimators, with its azimuth (degrees counter-clockwise
    from +x on the focal plane of a camera at orientation 0)."""

    name: str
    azimuth_deg: float
    collimators: tuple[Collimator, ...]

    def calibrated_angle_deg(self, beta_nominal_deg: float) -> float | None:
        for collimator in self.collimators:
            if collimator.beta_nominal_deg == beta_nominal_deg:
                return collimator.beta_deg
        return None


@dataclass(frozen=True)
class Calibrator:
    """A multicollimator calibrator: its banks and how they pair into diameters.

    ``diameters`` holds pairs of bank names (first side, second side), in the
    order of the calibrator file, e.g. ``(("I", "II"), ("III", "IV"))``.
    """

    banks: tuple[Bank, ...]
    diameters: tuple[tuple[str, str], ...]
    source: str = "calibrator"

    def bank(self, name: str) -> Bank | None:
        for bank in self.banks:
            if bank.name == name:
                return bank
        return None

    @cached_property
    def memo(self) -> dict:
        """Quantities derived from the calibrated angles, filled by the core on
        first use: re-verifying a history reduces thousands of plates against
        the same calibrator. Not a field: it takes no part in equality."""
        return {}

    def diameter_of(self, bank_names) -> tuple[str, str] | None:
        """The diameter (first, second) made of exactly these two banks, if any."""
        wanted = set(bank_names)
        for diameter in self.diameters:
            if set(diameter) == wanted:
                return diameter
        return None


@dataclass(frozen=True)
class RTable:
    """The measured distances r (mm) of one diameter of one plate.

    Angles are ascending; ``r_first_mm[i]`` and ``r_second_mm[i]`` are the
    images of the collimators at ``beta_nominal_deg[i]`` on the diameter's
    first and second bank. ``lines_first``/``lines_second`` give the line of
    the file each value came from, so later checks can point at it.
    """

    source: str
    banks: tuple[str, str]
    beta_nominal_deg: tuple[float, ...]
    r_first_mm: tuple[float, ...]
    r_second_mm: tuple[float, ...]
    lines_first: tuple[int, ...]
    lines_second: tuple[int, ...]
    header_line: int = 1

    @property
    def diameter_name(self) -> str:
        return "-".join(self.banks)
