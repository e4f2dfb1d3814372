"""The reduction of one plate (METHOD.md steps 1-9) and its results."""

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .distortion import distortion_mm
from .errors import RTableError
from .focal_length import (
    CFL_CRITERIA,
    DEFAULT_CFL_CRITERION,
    DEFAULT_FIT_MIN_DEG,
    cfl_shift_mm,
    efl_corrected_mm,
    efl_mm,
)
from .inputs import Calibrator, RTable
from .tipping import resultant_displacement_mm, unit_vector

# Nominal angles are read from text; a hair of slack keeps "20" a fit angle
# when the minimum is given as 20.0000000001 by a float round trip.
_ANGLE_SLACK_DEG = 1e-9

# A swapped pair is named when its half difference departs from the diameter's tipping by more than this
# (mm; ten times a comparator's u(r)) and fits the swapped reading four times better.
SWAP_MIN_DEPARTURE_MM = 0.04


def swapped_angles(half_difference_mm: np.ndarray, t: np.ndarray, beta_nominal_deg: np.ndarray) -> list[float]:
    """The nominal angles at which the two opposite images' r seem to have changed places (the banks swapped
    in one row, or a pair mislabelled).

    The tipping gives each angle a half difference h = c t^2 with one c for the diameter (step 4). Where the
    r of the two banks are swapped, h has the opposite sign: it departs from c t^2 (c from the other angles'
    median) by about 2 |h| and fits -c t^2. No lens does that; a swapped row moves epsilon (1A's I-II
    swapped at 30 degrees: 0.2549 to 0.1265 degrees), and averaging hides it from the distortion."""
    c = half_difference_mm / t**2
    if len(c) < 3:  # no consensus of the other angles to hold a row against
        return []
    found = []
    for j in range(len(c)):
        others = np.arange(len(c)) != j
        expected = float(np.median(c[others])) * t[j] ** 2
        departure, as_swapped = abs(half_difference_mm[j] - expected), abs(half_difference_mm[j] + expected)
        if departure > SWAP_MIN_DEPARTURE_MM and as_swapped < departure / 4:
            found.append(float(beta_nominal_deg[j]))
    return found


@dataclass(frozen=True, eq=False)
class DiameterResult:
    """Tables 5 and 8 of one diameter. Arrays run over ascending nominal angles."""

    banks: tuple[str, str]
    source: str
    beta_nominal_deg: np.ndarray
    t: np.ndarray
    d_first_mm: np.ndarray
    d_second_mm: np.ndarray
    used: np.ndarray
    efl_mm: float
    efl_corrected_mm: float
    f_tan_epsilon_mm: float
    delta_f_mm: float
    second_bank_azimuth_deg: float  # direction toward the second bank, fiducial frame

    @property
    def name(self) -> str:
        return "-".join(self.banks)

    @property
    def epsilon_deg(self) -> float:
        """The tipping of this diameter alone (step 4): atan(c / EFL)."""
        return math.degrees(math.atan(self.f_tan_epsilon_mm / self.efl_mm))

    @property
    def f_tan_epsilon_per_angle_mm(self) -> np.ndarray:
        """c(beta) of eq 23: h / t^2 with h = (D_b - D_a) / 2."""
        return self.half_difference_mm / self.t**2

    @property
    def cfl_mm(self) -> float:
        return self.efl_mm - self.delta_f_mm

    @property
    def half_difference_mm(self) -> np.ndarray:
        return (self.d_second_mm - self.d_first_mm) / 2.0

    @property
    def swapped_beta_deg(self) -> list[float]:
        return swapped_angles(self.half_difference_mm, self.t, self.beta_nominal_deg)

    @property
    def averaged_mm(self) -> np.ndarray:
        """Column 4: the compensated distortion averaged over both sides.

        The tipping terms of the two sides cancel in the mean, so this is
        also the mean of the measured distortions."""
        return (self.d_first_mm + self.d_second_mm) / 2.0

    def table8(self) -> list[dict]:
        """The seven columns of METHOD.md step 5, side a from the largest angle
        down, then side b upward (the order of Figure 5, left to right)."""
        tipping = self.f_tan_epsilon_mm * self.t**2
        averaged = self.averaged_mm
        shift = self.delta_f_mm * self.t
        columns = {
            "t": self.t.tolist(),
            "averaged_mm": averaged.tolist(),
            "cfl_shift_mm": shift.tolist(),
            "cfl_distortion_mm": (averaged + shift).tolist(),
        }
        beta = self.beta_nominal_deg.tolist()
        rows = []
        for bank, sign, measured, order in (
            (self.banks[0], 1.0, self.d_first_mm, range(len(beta) - 1, -1, -1)),
            (self.banks[1], -1.0, self.d_second_mm, range(len(beta))),
        ):
            side = {
                "measured_mm": measured.tolist(),
                "tipping_mm": (sign * tipping).tolist(),
                "compensated_mm": (measured + sign * tipping).tolist(),
                "departure_mm": (measured + sign * tipping - averaged).tolist(),
            }
            for i in order:
                rows.append({
                    "bank": bank,
                    "beta_deg": beta[i],
                    "t": columns["t"][i],
                    "measured_mm": side["measured_mm"][i],
                    "tipping_mm": side["tipping_mm"][i],
                    "compensated_mm": side["compensated_mm"][i],
                    "averaged_mm": columns["averaged_mm"][i],
                    "departure_mm": side["departure_mm"][i],
                    "cfl_shift_mm": columns["cfl_shift_mm"][i],
                    "cfl_distortion_mm": columns["cfl_distortion_mm"][i],
                })
        return rows

    def table5(self) -> list[dict]:
        """Table 5: the tipping from each pair of opposite images, largest angle first."""
        beta = self.beta_nominal_deg.tolist()
        d_first, d_second = self.d_first_mm.tolist(), self.d_second_mm.tolist()
        half = self.half_difference_mm.tolist()
        per_angle = self.f_tan_epsilon_per_angle_mm.tolist()
        used = self.used.tolist()
        return [
            {
                "beta_deg": beta[i],
                "d_first_mm": d_first[i],
                "d_second_mm": d_second[i],
                "half_difference_mm": half[i],
                "f_tan_epsilon_mm": per_angle[i],
                "used": used[i],
            }
            for i in range(len(beta) - 1, -1, -1)
        ]

    def to_dict(self) -> dict:
        return {
            "banks": list(self.banks),
            "source": self.source,
            "efl_mm": self.efl_mm,
            "efl_corrected_mm": self.efl_corrected_mm,
            "f_tan_epsilon_mm": self.f_tan_epsilon_mm,
            "epsilon_deg": self.epsilon_deg,
            "cfl_mm": self.cfl_mm,
            "delta_f_mm": self.delta_f_mm,
            "second_bank_azimuth_deg": self.second_bank_azimuth_deg,
            "rows": self.table5(),
            "table8": self.table8(),
            "swapped_beta_deg": self.swapped_beta_deg,
        }


@dataclass(frozen=True, eq=False)
class PlateResult:
    """The reduction of a plate: the plate-level values and, in ``diameters``,
    Tables 5 and 8 of each diameter.

    The arrays hold all diameters at once (k diameters, n nominal angles);
    the per-diameter views are built on first use."""

    orientation_deg: float
    fit_min_deg: float
    cfl_criterion: str
    banks: tuple[tuple[str, str], ...]
    sources: tuple[str, ...]
    beta_nominal_deg: np.ndarray  # (n,)
    used: np.ndarray  # (n,) the fit angles of step 4
    t: np.ndarray  # (k + 1, n) mean tangents of each diameter, then of the plate
    measured_mm: np.ndarray  # (2, k, n) distortion of the first sides, then the second (eq 22)
    curves_mm: np.ndarray  # (k + 1, n) column 4 of each diameter, then the plate's mean curve
    efl_per_diameter_mm: tuple[float, ...]
    efl_corrected_per_diameter_mm: tuple[float, ...]
    c_per_diameter_mm: tuple[float, ...]
    delta_f_per_curve_mm: tuple[float, ...]  # k diameters, then the plate
    center_image_mm: tuple[float, float]
    second_bank_azimuth_deg: tuple[float, ...]  # on the calibrator, at orientation 0

    @cached_property
    def diameters(self) -> tuple[DiameterResult, ...]:
        return tuple(
            DiameterResult(
                banks=banks,
                source=self.sources[k],
                beta_nominal_deg=self.beta_nominal_deg,
                t=self.t[k],
                d_first_mm=self.measured_mm[0, k],
                d_second_mm=self.measured_mm[1, k],
                used=self.used,
                efl_mm=self.efl_per_diameter_mm[k],
                efl_corrected_mm=self.efl_corrected_per_diameter_mm[k],
                f_tan_epsilon_mm=self.c_per_diameter_mm[k],
                delta_f_mm=self.delta_f_per_curve_mm[k],
                second_bank_azimuth_deg=(self.second_bank_azimuth_deg[k] - self.orientation_deg) % 360.0,
            )
            for k, banks in enumerate(self.banks)
        )

    @property
    def efl_mm(self) -> float:
        """EFL_mean of step 9: the mean of the diameters' EFL."""
        return sum(self.efl_per_diameter_mm) / len(self.efl_per_diameter_mm)

    @property
    def delta_f_mm(self) -> float:
        return self.delta_f_per_curve_mm[-1]

    @property
    def averaged_mm(self) -> np.ndarray:
        """The plate's distortion curve referred to EFL_mean: the mean of the
        diameters' column 4 (all four semi-diagonals)."""
        return self.curves_mm[-1]

    @property
    def cfl_mm(self) -> float:
        return self.efl_mm - self.delta_f_mm

    @property
    def f_tan_epsilon_mm(self) -> float:
        return math.hypot(*self.center_image_mm)

    @property
    def epsilon_deg(self) -> float:
        return math.degrees(math.atan(self.f_tan_epsilon_mm / self.efl_mm))

    @property
    def azimuth_deg(self) -> float:
        """Direction of d, degrees counter-clockwise from the fiducial +x axis (toward A)."""
        return math.degrees(math.atan2(self.center_image_mm[1], self.center_image_mm[0])) % 360.0

    @property
    def point_of_symmetry_mm(self) -> tuple[float, float]:
        """The point of symmetry relative to the central image: -d."""
        return -self.center_image_mm[0], -self.center_image_mm[1]

    @property
    def distortion_mm(self) -> np.ndarray:
        """The plate's distortion referred to its CFL at each nominal angle (step 9)."""
        return self.averaged_mm + self.delta_f_mm * self.t[-1]

    def to_dict(self) -> dict:
        x, y = self.center_image_mm
        px, py = self.point_of_symmetry_mm
        return {
            "orientation_deg": self.orientation_deg,
            "fit_min_deg": self.fit_min_deg,
            "cfl_criterion": self.cfl_criterion,
            "efl_mm": self.efl_mm,
            "cfl_mm": self.cfl_mm,
            "delta_f_mm": self.delta_f_mm,
            "tipping": {
                "f_tan_epsilon_mm": self.f_tan_epsilon_mm,
                "epsilon_deg": self.epsilon_deg,
                "azimuth_deg": self.azimuth_deg,
                "center_image_mm": {"x": x, "y": y},
            },
            "point_of_symmetry_mm": {"x": px, "y": py},
            "distortion": [
                {"beta_deg": float(beta), "mm": float(mm)}
                for beta, mm in zip(self.beta_nominal_deg.tolist(), self.distortion_mm.tolist())
            ],
            "diameters": [diameter.to_dict() for diameter in self.diameters],
        }


def reduce_plate(
    calibrator: Calibrator,
    rtables,
    *,
    orientation_deg: float = 0.0,
    fit_min_deg: float = DEFAULT_FIT_MIN_DEG,
    cfl_criterion: str = DEFAULT_CFL_CRITERION,
) -> PlateResult:
    """Reduce one plate by the NBS method with correction for tipping (Washer 1956).

    Parameters
    ----------
    calibrator : Calibrator
        The calibrator the plate was exposed on.
    rtables : iterable of RTable
        One r-table for each diameter of the calibrator, in any order.
    orientation_deg : float
        The camera's rotation omega about its axis (plate 1A: 0, 2B: 180).
    fit_min_deg : float
        Nominal angles at or above this are the fit angles of step 4.
    cfl_criterion : {"balanced", "least-squares"}
        How dF is chosen (step 6).

    Returns
    -------
    PlateResult
        Steps 1-9 of METHOD.md; ``.to_dict()`` is the documented JSON.

    Raises
    ------
    RTableError
        A diameter missing or given twice, diameters with different angles,
        or fewer than two fit angles.
    ValueError
        An unknown CFL criterion or a parameter that is not finite.
    """
    if cfl_criterion not in CFL_CRITERIA:
        raise ValueError(f"unknown CFL criterion {cfl_criterion!r}; expected one of {CFL_CRITERIA}")
    if not (math.isfinite(orientation_deg) and math.isfinite(fit_min_deg)):
        raise ValueError("orientation_deg and fit_min_deg must be finite")
    tables = _tables_by_diameter(calibrator, list(rtables))

    return _reduce_diameters(calibrator, tables, orientation_deg, fit_min_deg, cfl_criterion)


def _tables_by_diameter(calibrator: Calibrator, rtables: list[RTable]) -> list[RTable]:
    """The r-tables in the calibrator's order of diameters, one for each."""
    by_diameter: dict[tuple[str, str], RTable] = {}
    for table in rtables:
        if table.banks in by_diameter:
            raise RTableError(
                table.source, table.header_line,
                f"a second r-table for diameter {table.diameter_name} (the first is {by_diameter[table.banks].source})",
            )
        by_diameter[table.banks] = table
    missing = [d for d in calibrator.diameters if d not in by_diameter]
    if missing:
        source = rtables[0].source if rtables else "plate"
        names = ", ".join("-".join(d) for d in missing)
        raise RTableError(
            source, None,
            f"no r-table for diameter {names}; a plate needs one for each diameter of the calibrator",
        )
    tables = [by_diameter[d] for d in calibrator.diameters]
    first = tables[0]
    for table in tables[1:]:
        if table.beta_nominal_deg != first.beta_nominal_deg:
            raise RTableError(
                table.source, table.header_line,
                f"nominal angles {_angles(table)} differ from those of {first.source} ({_angles(first)}); "
                "the diameters of a plate need the same angles",
            )
    return tables


@dataclass(frozen=True, eq=False)
class _Geometry:
    """What a reduction needs of the calibrator for a set of diameters and
    angles, computed once per calibrator (see ``Calibrator.memo``)."""

    nominal: np.ndarray  # (n,) ascending nominal angles
    tan: np.ndarray  # (2, k, n) tan of calibrated angles: first sides, second sides
    t: np.ndarray  # (k + 1, n) mean tangents of each diameter, then of the plate
    two_t_squared: np.ndarray  # (k, n) the denominator of eq 23
    t0: tuple[float, ...]  # t at beta0 of each diameter (eq 8)
    tan0_sum: np.ndarray  # (k,) tan beta_a + tan beta_b at beta0 (eq 9)
    second_azimuth_deg: tuple[float, ...]  # azimuth of each diameter's second bank (step 7)


def _geometry(calibrator: Calibrator, tables) -> _Geometry:
    key = (tuple(table.banks for table in tables), tables[0].beta_nominal_deg)
    geometry = calibrator.memo.get(key)
    if geometry is None:
        diameters, angles = key
        calibrated = {(b.name, c.beta_nominal_deg): c.beta_deg for b in calibrator.banks for c in b.collimators}
        tan = np.tan(np.radians(
            [[[calibrated[d[side], beta] for beta in angles] for d in diameters] for side in (0, 1)]
        ))
        t = tan.sum(axis=0) / 2.0
        geometry = _Geometry(
            nominal=np.array(angles),
            tan=tan,
            t=np.vstack([t, t.mean(axis=0)]),
            two_t_squared=2.0 * t**2,
            t0=tuple(t[:, 0].tolist()),
            tan0_sum=tan[:, :, 0].sum(axis=0),
            second_azimuth_deg=tuple(calibrator.bank(d[1]).azimuth_deg for d in diameters),
        )
        for array in (geometry.nominal, geometry.tan, geometry.t, geometry.two_t_squared, geometry.tan0_sum):
            array.flags.writeable = False
        calibrator.memo[key] = geometry
    return geometry


def _reduce_diameters(calibrator, tables, orientation_deg, fit_min_deg, cfl_criterion) -> PlateResult:
    """Steps 1-9 on all diameters at once, as arrays of shape (sides, diameters, angles).

    Plates are reduced by the thousand when an auditor re-verifies a history,
    so the arithmetic is a few whole-array operations."""
    angles = tables[0].beta_nominal_deg
    # The angles ascend, so the fit angles (step 4) are the last fit_count.
    fit_count = sum(1 for beta in angles if beta >= fit_min_deg - _ANGLE_SLACK_DEG)
    if fit_count < 2:
        raise RTableError(
            tables[0].source, tables[0].header_line,
            f"{fit_count} nominal angle(s) at or above the fit minimum of {fit_min_deg:g} degrees "
            f"(angles: {_angles(tables[0])}); the tipping fit needs at least two",
        )
    count = len(tables)
    geometry = _geometry(calibrator, tables)
    r = np.array([[table.r_first_mm for table in tables], [table.r_second_mm for table in tables]])

    # Steps 1-4; beta0, the smallest nominal angle, is column 0.
    efl = efl_mm(r[0, :, 0] + r[1, :, 0], geometry.tan0_sum)
    d = distortion_mm(r, efl[:, None], geometry.tan)
    per_angle = (d[1] - d[0]) / geometry.two_t_squared  # eq 23: h / t^2, h = (D_b - D_a) / 2
    c = (per_angle[:, -fit_count:].sum(axis=1) / fit_count).tolist()

    # Step 7: the resultant displacement of the central image.
    center = resultant_displacement_mm(
        (*unit_vector(azimuth, orientation_deg), c_mm) for azimuth, c_mm in zip(geometry.second_azimuth_deg, c)
    )
    efl_list = efl.tolist()
    epsilon = math.atan(math.hypot(*center) / (sum(efl_list) / count))

    # Steps 6 and 9: dF of each diameter and of the plate's mean curve in one go.
    curves = np.empty((count + 1, len(angles)))
    curves[:count] = (d[0] + d[1]) / 2.0
    curves[count] = curves[:count].sum(axis=0) / count
    return PlateResult(
        orientation_deg=float(orientation_deg),
        fit_min_deg=float(fit_min_deg),
        cfl_criterion=cfl_criterion,
        banks=tuple(table.banks for table in tables),
        sources=tuple(table.source for table in tables),
        beta_nominal_deg=geometry.nominal,
        used=geometry.nominal >= fit_min_deg - _ANGLE_SLACK_DEG,
        t=geometry.t,
        measured_mm=d,
        curves_mm=curves,
        efl_per_diameter_mm=tuple(efl_list),
        efl_corrected_per_diameter_mm=tuple(
            efl_corrected_mm(f, epsilon, t0) for f, t0 in zip(efl_list, geometry.t0)
        ),
        c_per_diameter_mm=tuple(c),
        delta_f_per_curve_mm=tuple(cfl_shift_mm(curves, geometry.t, cfl_criterion).tolist()),
        center_image_mm=center,
        second_bank_azimuth_deg=geometry.second_azimuth_deg,
    )


def _angles(table: RTable) -> str:
    return ", ".join(f"{b:g}" for b in table.beta_nominal_deg)


def semi_diagonal_distortion(result: dict) -> dict:
    """Distortion referred to the plate's CFL along each semi-diagonal (bank): the USGS layout.

    An image's distortion referred to the CFL is its distortion compensated
    for tipping (Table 8 column 3) plus ``(EFL_d - CFL) t``, with the EFL and
    mean tangent t of its diameter.

    Returns ``{"banks": [...], "rows": [{"beta_deg", "values": [...], "average"}],
    "largest_departure_mm"}``, rows by ascending angle, values in bank order.
    """
    cfl = result["cfl_mm"]
    banks, by_bank = [], {}
    for diameter in result["diameters"]:
        shift = diameter["efl_mm"] - cfl
        for row in diameter["table8"]:
            if row["bank"] not in by_bank:
                banks.append(row["bank"])
                by_bank[row["bank"]] = {}
            by_bank[row["bank"]][row["beta_deg"]] = row["compensated_mm"] + shift * row["t"]
    angles = sorted(set.intersection(*(set(v) for v in by_bank.values())))
    rows, largest = [], 0.0
    for beta in angles:
        values = [by_bank[bank][beta] for bank in banks]
        average = sum(values) / len(values)
        largest = max(largest, *(abs(v - average) for v in values))
        rows.append({"beta_deg": beta, "values": values, "average": average})
    return {"banks": banks, "rows": rows, "largest_departure_mm": largest}

