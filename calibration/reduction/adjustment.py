"""The calibration adjustment (METHOD.md part 2): what a certificate certifies.

One weighted least-squares adjustment of every measured r of every plate of a
calibration, with an exact 3-D model of calibrator and camera:

- each collimator's direction from its calibrated angle, the angles being
  parameters tied to the calibrator file by pseudo-observations (one
  calibrator: their errors are common to every plate);
- a tip T fixed to the calibrator set-up, each plate's own departure from it
  (tip repeatability, with pseudo-observations), and a camera-fixed deviation P
  (separable only when the plates span two or more orientations);
- the principal distance f, a radial distortion polynomial about the point of
  symmetry and, when a test of nested models asks for it, a 2-theta term (the
  two diameters of a real lens differ);
- the error of pointing each plate's central image, with its own
  pseudo-observation.

What the r-tables cannot see (the comparator's scale, its temperature, each
plate's emulsion dome, a dome common to every plate, the lens's decentring) is
budgeted with its own correlation structure: one scale for every plate, one
dome per plate, one dome for them all.

Each plate is also adjusted alone: where the plates disagree beyond their own
uncertainties (Cochran's Q), the spread between them is estimated from the
plates themselves (DerSimonian-Laird) and budgeted with its degrees of freedom.
Each measured r is tested for a blunder by its normalised residual (data
snooping: Baarda's w, or Pope's tau where the model check fails).

Part 1's reduction (``reduce_plate``) gives the starting values and stays the
laboratory's first look at each plate. The Jacobian is exact, by complex-step
differentiation of the model (every operation in it is analytic), so the
solver converges to the tolerance of double precision.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, special, stats

from .coefficients import COEFFICIENT_NAMES, COEFFICIENT_UNITS, USUAL_FIELD_ANGLES_DEG, field_angles
from .fiducials import CENTRAL, COLLIMATION_MARKS, CORNER_MARKS, fiducial_frame, mark_distances
from .focal_length import CFL_CRITERIA, DEFAULT_CFL_CRITERION, DEFAULT_FIT_MIN_DEG, cfl_shift_mm
from .inputs import Calibrator
from .plate import reduce_plate

# Image radii are scaled by 100 mm in the distortion polynomial, so that
# K1..K3 are of like size and the normal equations stay well conditioned.
RHO_SCALE_MM = 100.0
# Three radial terms (rho^3, rho^5, rho^7) represent the lenses of aerial
# mapping cameras to well under a micrometre over 45 degrees (METHOD.md part 2).
RADIAL_TERMS = 3
# The 2-theta term 100 (e3 s^3 + e5 s^5) sin 2 theta: two coefficients.
ASYMMETRY_NAMES = ("e3", "e5")
# "test": the 2-theta term is used when the F test of nested models asks for it at this level.
ASYMMETRY_CHOICES = ("test", "always", "never")
MODEL_TEST_LEVEL = 0.01
COVERAGE_PROBABILITY = 0.95
Z_95 = float(stats.norm.ppf(0.975))  # k for infinite degrees of freedom: 1.960
# The 2-D 95 % region of a normal vector: its covariance ellipse scaled by sqrt(chi2_2(0.95)) = 2.448.
CHI2_2_95 = float(stats.chi2.ppf(COVERAGE_PROBABILITY, 2))
# |T| below this many standard uncertainties has no meaningful azimuth.
AZIMUTH_MIN_SIGMAS = 2.0
# A calibration is separable into T and P when two orientations differ by more than this.
ORIENTATION_SLACK_DEG = 1e-6
_COMPLEX_STEP = 1e-30
# Stored with every evaluation, so a certified figure can be traced to the code that made it.
# 1.1: distortion at the field angles, coefficients; 1.2: fiducials; 2.0: the 2-theta term and its test,
# tip repeatability, per-plate dome, temperature, decentring bound, k from effective degrees of freedom.
# 2.1: a dome common to every plate, the Birge ratio never scales stated external inputs, the spread
# between plates, blunders named.
ADJUSTMENT_VERSION = "2.1.0"
# Data snooping: the probability that a calibration with no blunder names one (Sidak over its readings).
OUTLIER_FAMILY_LEVEL = 0.01
OUTLIER_MAX_NAMED = 5
# Cochran's Q on the plates' CFLs: the plates disagree beyond their own uncertainties.
BETWEEN_PLATES_LEVEL = 0.01
# The method an evaluation was made with, so that an issued certificate is reproduced by its own: "2.0" grew
# every adjusted input by the Birge ratio (the calibrated angles too), took a decentring bound as uniform on
# its disc and budgeted no spread between plates.
METHODS = ("2.0", "2.1")
METHOD = "2.1"
# Central differences on the comparator coordinates of the marks (mm): smooth functions of them.
_MARK_STEP_MM = 1e-5
FIDUCIAL_FRAME = "origin FC (where lines A-B and C-D cross), +x along B->A, +y perpendicular toward C"
METHOD_NAME = ("weighted least-squares adjustment of all plates, linear propagation (JCGM 100), "
               "k from the effective degrees of freedom (Welch-Satterthwaite)")
# Where the basis of every expanded uncertainty is stated.
EXPANDED_BASIS = ("U = k u, k the Student t factor for a coverage probability of 95 % at the effective degrees "
                  "of freedom (Welch-Satterthwaite, JCGM 100 G.4); 1.960 where they are infinite")
DECENTRING_STATEMENT = ("not determined from radial r-tables: its radial part, 3 (P1 x + P2 y) rho, moves the "
                        "images like a tip and so the point of symmetry by 3 P f^2; budgeted from the stated bound")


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


@dataclass(frozen=True)
class BudgetLine:
    """One source of uncertainty: its own standard uncertainty, how it acts (its correlation
    structure), its degrees of freedom (None: infinite), and what it adds (k = 1, mm) to the CFL,
    to the distortion at the largest angle and to the point of symmetry (root sum of squares of x and y)."""

    source: str
    standard_uncertainty: float
    unit: str
    cfl_mm: float
    distortion_max_angle_mm: float
    point_of_symmetry_mm: float | None
    structure: str = ""
    dof: float | None = None

    def to_dict(self) -> dict:
        return {"source": self.source, "standard_uncertainty": self.standard_uncertainty, "unit": self.unit,
                "structure": self.structure, "dof": self.dof,
                "cfl_mm": self.cfl_mm, "distortion_max_angle_mm": self.distortion_max_angle_mm,
                "point_of_symmetry_mm": self.point_of_symmetry_mm}


@dataclass(frozen=True)
class PlateFit:
    """How one plate sits in the adjustment: its residuals r(model) - r(measured)."""

    orientation_deg: float
    residual_rms_mm: float
    residuals: tuple[tuple[str, float, float], ...]  # (bank, nominal angle, residual mm)
    pointing_error_mm: tuple[float, float]
    tip_departure_deg: tuple[float, float] = (0.0, 0.0)  # the plate's own tip about the common one
    dome_mm: float = 0.0  # the plate's emulsion dome h, as adjusted
    alone: dict | None = None  # the plate adjusted alone: its own figures and E_n against the certified ones

    def to_dict(self) -> dict:
        return {
            "orientation_deg": self.orientation_deg,
            "residual_rms_mm": self.residual_rms_mm,
            "pointing_error_mm": {"x": self.pointing_error_mm[0], "y": self.pointing_error_mm[1]},
            "tip_departure_deg": {"x": self.tip_departure_deg[0], "y": self.tip_departure_deg[1]},
            "dome_mm": self.dome_mm,
            "alone": self.alone,
            "residuals": [{"bank": bank, "beta_deg": beta, "mm": mm} for bank, beta, mm in self.residuals],
        }


@dataclass(frozen=True, eq=False)
class CalibrationAdjustment:
    """The certified figures of a calibration and how they were obtained."""

    cfl_criterion: str
    fit_min_deg: float
    inputs: dict
    cfl_mm: Quantity
    principal_distance_mm: Quantity
    distortion: tuple[tuple[float, Quantity], ...]  # (nominal angle deg, distortion referred to the CFL)
    point_of_symmetry_mm: tuple[Quantity, Quantity] | None
    epsilon_deg: Quantity
    tipping_azimuth_deg: float | None
    separable: bool
    sigma0: float
    dof: int
    chi2: float
    p_value: float
    uncertainty_scale: float
    budget: tuple[BudgetLine, ...]
    plates: tuple[PlateFit, ...]
    radial_coefficients: tuple[float, ...]
    distortion_at_angles: tuple[tuple[float, Quantity], ...] = ()  # (field angle deg, referred to the CFL)
    coefficients: tuple[Quantity, ...] = ()  # K0..K4 of Delta r = sum K_i rho^(2i+1), rho at the CFL
    coefficient_covariance: tuple[tuple[float, ...], ...] = ()
    semi_diagonals: tuple = ()  # the document's "distortion_semi_diagonals"
    fiducials: dict | None = None  # the document's "fiducials" (None without fiducial files)
    tipping_azimuth: Quantity | None = None  # degrees, calibrator frame
    point_of_symmetry_region: dict | None = None  # region_95 of the point of symmetry from the PPA
    model_selection: dict | None = None  # which distortion terms, and the test that chose them
    asymmetry: tuple[tuple[float, Quantity], ...] = ()  # (field angle, 100 (e3 s^3 + e5 s^5)), when used
    reading_noise: dict | None = None  # u(r) stated, and its Type A estimate from the plates
    between_plates: dict | None = None  # the plates' spread beyond their own uncertainties
    outlier_test: dict | None = None  # data snooping: the test, its level, the largest normalised residual
    outliers: tuple = ()  # the readings it names: {plate, orientation_deg, file, line, bank, beta_deg, ...}
    other_criterion: dict | None = None  # the CFL by the other criterion, from the same adjustment

    @property
    def model_check_failed(self) -> bool:
        """The chi-squared test rejects the model at the 1 % level: the plates disagree."""
        return self.p_value < 0.01

    @property
    def asymmetry_used(self) -> bool:
        return bool(self.asymmetry)

    def to_dict(self) -> dict:
        pos = self.point_of_symmetry_mm
        names = COEFFICIENT_NAMES[:RADIAL_TERMS + 1]
        covariance = np.array(self.coefficient_covariance)[:RADIAL_TERMS + 1, :RADIAL_TERMS + 1]
        sd = np.sqrt(np.diag(covariance))
        correlation = covariance / np.outer(sd, sd) if np.all(sd > 0) else np.eye(len(names))
        return {
            "method": METHOD_NAME,
            "cfl_criterion": self.cfl_criterion,
            "fit_min_deg": self.fit_min_deg,
            "inputs": dict(self.inputs),
            # the factor of an infinite number of degrees of freedom; each quantity carries its own
            "coverage_factor": Z_95,
            "coverage_probability": COVERAGE_PROBABILITY,
            "expanded_uncertainty_basis": EXPANDED_BASIS,
            "cfl_mm": self.cfl_mm.to_dict(),
            "principal_distance_mm": self.principal_distance_mm.to_dict(),
            "distortion": [{"beta_deg": beta, "mm": q.to_dict()} for beta, q in self.distortion],
            "point_of_symmetry_mm": None if pos is None else {"x": pos[0].to_dict(), "y": pos[1].to_dict(),
                                                              "region_95": self.point_of_symmetry_region},
            "tipping": {"epsilon_deg": self.epsilon_deg.to_dict(), "azimuth_deg": self.tipping_azimuth_deg,
                        "azimuth": None if self.tipping_azimuth is None else self.tipping_azimuth.to_dict(),
                        "frame": "calibrator", "separable_from_camera": self.separable},
            "model_check": {"sigma0": self.sigma0, "dof": self.dof, "chi2": self.chi2, "p_value": self.p_value,
                            "failed": self.model_check_failed, "uncertainty_scale": self.uncertainty_scale,
                            "level": 0.01},
            "reading_noise": self.reading_noise,
            "between_plates": self.between_plates,
            "outlier_test": self.outlier_test,
            "outliers": [dict(item) for item in self.outliers],
            "cfl_other_criterion": self.other_criterion,
            "budget": [line.to_dict() for line in self.budget],
            "plates": [plate.to_dict() for plate in self.plates],
            "distortion_model": {"terms": len(self.radial_coefficients), "rho_scale_mm": RHO_SCALE_MM,
                                 "coefficients": list(self.radial_coefficients),
                                 "asymmetry_used": self.asymmetry_used,
                                 "selection": self.model_selection},
            "distortion_at_angles": [{"beta_deg": beta, "mm": q.to_dict()} for beta, q in self.distortion_at_angles],
            "asymmetry_at_angles": [{"beta_deg": beta, "mm": q.to_dict()} for beta, q in self.asymmetry],
            "distortion_semi_diagonals": list(self.semi_diagonals),
            "coefficients": {
                **{name: q.to_dict() for name, q in zip(COEFFICIENT_NAMES, self.coefficients)},
                "units": dict(zip(COEFFICIENT_NAMES, COEFFICIENT_UNITS)),
                "covariance": [list(row) for row in self.coefficient_covariance],
                "correlation": {"names": list(names), "matrix": [[float(v) for v in row] for row in correlation]},
                "polynomial": "Delta r = K0 rho + K1 rho^3 + K2 rho^5 + K3 rho^7 + K4 rho^9; rho = CFL tan beta "
                              "and Delta r in mm, positive outward; K4 = 0: the model has three radial terms",
                # the USGS states coefficients as corrections of the measured position: the opposite sign
                "correction_convention": {name: -q.value if q.value else 0.0
                                          for name, q in zip(COEFFICIENT_NAMES, self.coefficients)},
                "decentring": DECENTRING_STATEMENT,
            },
            "fiducials": self.fiducials,
        }


def adjust_calibration(
    calibrator: Calibrator,
    plates,
    *,
    cfl_criterion: str = DEFAULT_CFL_CRITERION,
    fit_min_deg: float = DEFAULT_FIT_MIN_DEG,
    u_r_mm: float = 0.002,
    u_beta_deg: float = 0.000278,
    u_center_mm: float = 0.001,
    scale_ppm: float = 0.0,
    flatness_mm: float = 0.0,
    platen_flatness_mm: float = 0.0,
    u_tip_repeat_deg: float = 0.0,
    temperature_c: float = 20.0,
    u_temperature_c: float = 0.0,
    expansion_ppm_per_k: float = 0.0,
    decentring_mm: float = 0.0,
    asymmetry: str = "test",
    field_angles_deg=USUAL_FIELD_ANGLES_DEG,
    fiducials=None,
    u_fiducial_mm: float = 0.001,
    method: str = METHOD,
) -> CalibrationAdjustment:
    """Adjust every plate of a calibration at once and certify its figures.

    Parameters
    ----------
    calibrator : Calibrator
        The calibrator every plate was exposed on (calibrated angles from its file).
    plates : list of (orientation_deg, list of RTable)
        Each plate's orientation omega and its r-tables, one per diameter.
    cfl_criterion : {"balanced", "least-squares"}
        How the CFL is chosen from the certified distortion curve.
    fit_min_deg : float
        Fit angles of Part 1's tipping (the starting values only).
    u_r_mm : float
        Standard uncertainty of one measured r (comparator, random). Must be > 0.
    u_beta_deg : float
        Standard uncertainty of each calibrated collimator angle (degrees).
    u_center_mm : float
        Standard uncertainty of pointing the central image, per coordinate.
    scale_ppm : float
        Standard uncertainty of the comparator's scale (ppm): one s for every plate, every r scaled by 1 + s.
    flatness_mm : float
        Standard uncertainty of each plate's emulsion dome h_j, z_j(rho) = h_j (rho / f)^2: every image
        of plate j moved radially by -z_j tan(beta); one h_j per plate.
    platen_flatness_mm : float
        Standard uncertainty of one dome h common to every plate of the calibration (the camera's platen,
        the plate holder): z(rho) = h (rho / f)^2 added to each plate's own; one parameter with its
        pseudo-observation. Like K1, it reaches the CFL at full size whatever the number of plates.
    u_tip_repeat_deg : float
        Standard uncertainty, per component, of each plate's own set-up tip about the common T
        (degrees): parameters with pseudo-observations, as the pointing errors.
    temperature_c, u_temperature_c, expansion_ppm_per_k : float
        The temperature of the plates on the comparator, its standard uncertainty, and the expansion
        of the plate glass less that of the comparator's scale (ppm/K): every r is corrected to 20 degC
        by 1 - alpha (t - 20), and alpha u(t) budgeted as a scale common to every plate.
    decentring_mm : float
        A stated bound on the lens's decentring profile sqrt(P1^2 + P2^2) rho^2 at the largest nominal
        angle (mm): not determined from radial r-tables, budgeted (rectangular) on the point of symmetry.
    asymmetry : {"test", "always", "never"}
        The 2-theta term 100 (e3 s^3 + e5 s^5) sin 2 theta: used when the F test of nested models
        rejects the radial model at the 1 % level ("test"), or always, or never.
    field_angles_deg : sequence of float
        Where the distortion is stated besides the nominal angles (those beyond the
        calibrator's largest angle are left out).
    fiducials : list of (FiducialFile or None), optional
        Each plate's fiducial file (``read_fiducials``), in the order of ``plates``:
        the fiducial centre, the marks, the PPA and the point of symmetry in the
        fiducial frame come from the plates that have one.
    u_fiducial_mm : float
        Standard uncertainty of pointing a fiducial mark, per coordinate (mm).
    method : {"2.1", "2.0"}
        "2.0" reproduces evaluations made before 2.1 (``METHODS``); new work uses the default.

    Returns
    -------
    CalibrationAdjustment
        ``.to_dict()`` is the document of ``manage.py certify --json``.

    Raises
    ------
    RTableError
        A plate whose r-tables Part 1 refuses (the same messages as ``reduce_plate``).
    ValueError
        No plates, an unknown criterion, an uncertainty that is negative or not
        finite, or a calibration the adjustment cannot determine.
    """
    if cfl_criterion not in CFL_CRITERIA:
        raise ValueError(f"unknown CFL criterion {cfl_criterion!r}; expected one of {CFL_CRITERIA}")
    if asymmetry not in ASYMMETRY_CHOICES:
        raise ValueError(f"unknown asymmetry choice {asymmetry!r}; expected one of {ASYMMETRY_CHOICES}")
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected one of {METHODS}")
    uncertainties = {"u_r_mm": u_r_mm, "u_beta_deg": u_beta_deg, "u_center_mm": u_center_mm,
                     "scale_ppm": scale_ppm, "flatness_mm": flatness_mm, "platen_flatness_mm": platen_flatness_mm,
                     "u_tip_repeat_deg": u_tip_repeat_deg, "u_temperature_c": u_temperature_c,
                     "decentring_mm": decentring_mm}
    for name, value in {**uncertainties, "u_fiducial_mm": u_fiducial_mm}.items():
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be a finite number, not negative; got {value!r}")
        if value > _PLAUSIBLE_MAX[name]:
            raise ValueError(f"{name} must be at most {_PLAUSIBLE_MAX[name]:g} (a standard uncertainty of this "
                             f"method); got {value!r}")
    for name, value, low, high in (("temperature_c", temperature_c, -50.0, 100.0),
                                   ("expansion_ppm_per_k", expansion_ppm_per_k, -100.0, 100.0)):
        if not (math.isfinite(value) and low <= value <= high):
            raise ValueError(f"{name} must be a number from {low:g} to {high:g}; got {value!r}")
    if u_r_mm < 1e-6:
        raise ValueError(f"u_r_mm must be at least 1e-6 mm: it weighs every measured r; got {u_r_mm!r}")
    plates = [(float(orientation), list(tables)) for orientation, tables in plates]
    if not plates:
        raise ValueError("a calibration needs at least one plate")
    starts = [reduce_plate(calibrator, tables, orientation_deg=orientation, fit_min_deg=fit_min_deg,
                           cfl_criterion=cfl_criterion) for orientation, tables in plates]
    fiducials = list(fiducials) if fiducials is not None else [None] * len(plates)
    if len(fiducials) != len(plates):
        raise ValueError(f"{len(fiducials)} fiducial entries for {len(plates)} plates; give one per plate (or None)")
    # r corrected to 20 degC: the plate glass and the comparator's scale expand differently
    thermal = 1.0 - expansion_ppm_per_k * 1e-6 * (temperature_c - 20.0)
    options = {"u_r_mm": u_r_mm, "u_beta_deg": u_beta_deg, "u_center_mm": u_center_mm,
               "u_tip_repeat_deg": u_tip_repeat_deg, "flatness_mm": flatness_mm,
               "platen_flatness_mm": platen_flatness_mm, "field_angles_deg": field_angles_deg, "r_factor": thermal}
    model = _Model(calibrator, plates, asymmetry=False, **options)
    solution = _solve(model, model.start(starts))
    selection = {"radial_terms": RADIAL_TERMS, "asymmetry": asymmetry, "test": None}
    if asymmetry != "never":
        # readings gone wrong in the radial model are set aside for the test of the 2-theta term: one blunder on
        # a diagonal bank must not pass for the lens's diameters differing
        dof0, _, sigma0_radial, p_radial, _ = _fit_statistics(model, solution[1])
        _, named_radial, set_aside = _snoop(model, solution[1], solution[2], sigma0=sigma0_radial, dof=dof0,
                                            model_check_failed=dof0 > 0 and p_radial < 0.01)
        wider = _Model(calibrator, plates, asymmetry=True, **options)
        if not wider.asymmetry_observable:
            selection["test"] = {"note": "not testable: no bank lies near a diagonal (sin 2 theta = 0)"}
        else:
            try:
                wide_solution = _solve(wider, wider.widen(solution[0]))
            except ValueError as error:  # the radial model stands; say why the wider one does not
                selection["test"] = {"note": f"not testable: {error}"}
            else:
                test = _nested_test(model, solution, wider, wide_solution, set_aside)
                test["readings_set_aside"] = list(named_radial)
                selection["test"] = test
                if asymmetry == "always" or test["rejects_radial"]:
                    model, solution = wider, wide_solution
    selection["asymmetry_used"] = model.asymmetry
    selection["terms"] = ["K1", "K2", "K3"] + (list(ASYMMETRY_NAMES) if model.asymmetry else [])
    selection["orientation_note"] = _asymmetry_frame_note(model)
    uncertainties |= {"temperature_c": temperature_c, "expansion_ppm_per_k": expansion_ppm_per_k,
                      "asymmetry": asymmetry}
    alone = []
    if len(plates) >= 2 and method != "2.0":  # each plate adjusted alone, with the model the calibration chose
        for plate, start in zip(plates, starts):
            single = _Model(calibrator, [plate], asymmetry=model.asymmetry, **options)
            try:
                alone.append((single, _solve(single, single.start([start]))))
            except ValueError as error:
                alone.append((single, str(error)))
    return _certify(model, solution, starts, cfl_criterion=cfl_criterion, fit_min_deg=fit_min_deg,
                    uncertainties=uncertainties, fiducials=fiducials, u_fiducial_mm=u_fiducial_mm,
                    selection=selection, alone=alone, method=method)


# The largest standard uncertainty of each input that this method can mean (beyond it the adjustment is no longer
# linear, or the input is a typing error): mm, degrees, ppm, degC.
_PLAUSIBLE_MAX = {"u_r_mm": 1.0, "u_beta_deg": 1.0, "u_center_mm": 1.0, "scale_ppm": 1e4, "flatness_mm": 1.0,
                  "platen_flatness_mm": 1.0, "u_tip_repeat_deg": 1.0, "u_temperature_c": 100.0, "decentring_mm": 1.0,
                  "u_fiducial_mm": 1.0}


def _nested_test(narrow, narrow_solution, wide, wide_solution, set_aside=()) -> dict:
    """The F test of the radial model (narrow) against the one with the 2-theta term (wide):
    F = ((chi2_0 - chi2_1) / q) / (chi2_1 / nu_1), q = 2 added parameters, at MODEL_TEST_LEVEL; both
    chi-squared without the readings ``set_aside`` (rows the radial model's blunder test names)."""
    chi2_0 = _chi2_without(*narrow_solution[1:], set_aside)
    chi2_1 = _chi2_without(*wide_solution[1:], set_aside)
    added = wide.size - narrow.size
    dof_0, dof_1 = narrow.n_obs - narrow.size - len(set_aside), wide.n_obs - wide.size - len(set_aside)
    if dof_1 <= 0:
        statistic, p_value = float("nan"), float("nan")
    elif chi2_1 <= 1e-18 * wide.n_obs:  # noise-free data: either model fits exactly, or only the wider one does
        statistic = float("inf") if chi2_0 > 1e-12 * narrow.n_obs else 0.0
        p_value = 0.0 if statistic else 1.0
    else:
        statistic = max(chi2_0 - chi2_1, 0.0) / added / (chi2_1 / dof_1)
        p_value = float(stats.f.sf(statistic, added, dof_1))
    rejects = bool(p_value < MODEL_TEST_LEVEL)
    return {"name": "F test of nested models (radial against radial + 2-theta)", "level": MODEL_TEST_LEVEL,
            "statistic": statistic if math.isfinite(statistic) else None, "dof": [added, dof_1],
            "p_value": p_value if math.isfinite(p_value) else None, "rejects_radial": rejects,
            "sigma0_radial": math.sqrt(chi2_0 / dof_0) if dof_0 > 0 else None,
            "sigma0_with_asymmetry": math.sqrt(chi2_1 / dof_1) if dof_1 > 0 else None}


def _chi2_without(residuals, jacobian, rows) -> float:
    """The adjustment's chi-squared with ``rows`` set aside, linearised at its solution."""
    if not len(rows):
        return float(residuals @ residuals)
    active = np.ones(len(residuals), dtype=bool)
    active[list(rows)] = False
    step = np.linalg.lstsq(jacobian[active], -residuals[active], rcond=None)[0]
    rest = residuals[active] + jacobian[active] @ step
    return float(rest @ rest)


def _asymmetry_frame_note(model) -> str:
    """Whether a 2-theta pattern can be told camera-fixed from calibrator-fixed with these orientations."""
    doubled = {round((2 * w) % 360.0, 6) % 360.0 for w in model.orientations_deg}
    if len(doubled) >= 2 and any(_angle_apart_deg(a, b) > 1.0 for a in doubled for b in doubled):
        return ("the plates' orientations differ by other than 0 or 180 degrees: a 2-theta pattern fixed to "
                "the camera is told from one fixed to the calibrator (modelled as the lens's)")
    which = "with one orientation" if not model.separable else "with plates at 0 and 180 degrees only"
    return (f"{which}, a 2-theta pattern cannot be told camera-fixed (the lens) from calibrator-fixed (the "
            "collimators): it is stated as the lens's; plates at 90 degrees tell them apart")


class _Model:
    """The observation equations of METHOD.md part 2, evaluated for a batch of
    parameter vectors at once (rows of X, real or complex)."""

    def __init__(self, calibrator, plates, *, u_r_mm, u_beta_deg, u_center_mm, u_tip_repeat_deg=0.0,
                 platen_flatness_mm=0.0,
                 flatness_mm=0.0, asymmetry=False, field_angles_deg=(), r_factor=1.0):
        self.u_r_mm = u_r_mm
        self.flatness_mm = flatness_mm
        self.platen_mm = platen_flatness_mm
        self.u_beta_rad = math.radians(u_beta_deg)
        self.u_center_mm = u_center_mm
        self.u_tip_rad = math.radians(u_tip_repeat_deg)
        self.asymmetry = asymmetry
        self.orientations_deg = tuple(orientation for orientation, _ in plates)
        distinct = []
        for orientation in self.orientations_deg:
            if all(_angle_apart_deg(orientation, seen) > ORIENTATION_SLACK_DEG for seen in distinct):
                distinct.append(orientation)
        self.separable = len(distinct) >= 2

        collimators: dict[tuple[str, float], int] = {}
        beta_file, plate_index, collimator_index, azimuth, r_obs, labels, read = [], [], [], [], [], [], []
        for j, (_, tables) in enumerate(plates):
            for table in tables:
                for side, values, lines in ((0, table.r_first_mm, table.lines_first),
                                            (1, table.r_second_mm, table.lines_second)):
                    bank = calibrator.bank(table.banks[side])
                    for nominal, r, line in zip(table.beta_nominal_deg, values, lines or (None,) * len(values)):
                        key = (bank.name, nominal)
                        if key not in collimators:
                            collimators[key] = len(beta_file)
                            beta_file.append(math.radians(bank.calibrated_angle_deg(nominal)))
                        plate_index.append(j)
                        collimator_index.append(collimators[key])
                        azimuth.append(math.radians(bank.azimuth_deg))
                        r_obs.append(r)
                        labels.append(key)
                        read.append((table.source, line))
        self.labels = tuple(labels)
        self.read_from = tuple(read)  # (file, line) of every r
        self.nominal_deg = np.array(sorted({nominal for _, nominal in collimators}))
        self.field_deg = np.array(field_angles(field_angles_deg, self.nominal_deg))
        self.beta_file_rad = np.array(beta_file)
        self.plate_index = np.array(plate_index)
        self.collimator_index = np.array(collimator_index)
        self.cos_azimuth, self.sin_azimuth = np.cos(azimuth), np.sin(azimuth)
        self.r_factor = r_factor  # the correction to 20 degC, for the marks read on the same comparator
        self.r_measured_mm = np.array(r_obs)
        self.r_obs_mm = self.r_measured_mm * r_factor
        omega = np.radians(self.orientations_deg)
        # R_z(-omega): the camera turned counter-clockwise by omega (METHOD.md part 2).
        self.turn = np.array([[[math.cos(w), math.sin(w), 0.0], [-math.sin(w), math.cos(w), 0.0], [0.0, 0.0, 1.0]]
                              for w in omega])
        # sin 2 theta of each image's semi-diagonal in the camera (the 2-theta term is seen where it is not 0)
        camera_azimuth = np.array(azimuth) - omega[self.plate_index]
        self.asymmetry_observable = bool(np.max(np.abs(np.sin(2 * camera_azimuth))) > 0.5)

        # The parameter vector: f, K1..K3, e3 and e5 (with the 2-theta term), T, P (when separable), then
        # the parameters with pseudo-observations: each plate's tip departure (units of u_tip), each plate's
        # emulsion dome (units of u_flatness), the dome common to every plate (units of u_platen), pointing
        # errors (units of u_center), calibrated angles (corrections in units of u_beta).
        # An input whose uncertainty is zero is held fixed, not estimated.
        self.n_plates = len(plates)
        self.n_repeat = 2 * self.n_plates if self.u_tip_rad > 0 else 0
        self.n_dome = self.n_plates if flatness_mm > 0 else 0
        self.n_platen = 1 if platen_flatness_mm > 0 else 0
        self.n_pointing = 2 * self.n_plates if u_center_mm > 0 else 0
        self.n_angles = len(beta_file) if self.u_beta_rad > 0 else 0
        self.i_k = 1
        self.i_e = self.i_k + RADIAL_TERMS
        self.i_t = self.i_e + (len(ASYMMETRY_NAMES) if asymmetry else 0)
        self.i_p = self.i_t + 2
        self.i_w = self.i_p + (2 if self.separable else 0)
        self.i_h = self.i_w + self.n_repeat
        self.i_g = self.i_h + self.n_dome
        self.i_c = self.i_g + self.n_platen
        self.i_z = self.i_c + self.n_pointing
        self.size = self.i_z + self.n_angles
        self.n_r = len(r_obs)
        self.n_obs = self.n_r + self.size - self.i_w
        # the columns of ``certified``
        n, m = len(self.nominal_deg), len(self.field_deg)
        self.columns = {"cfl": 0, "f": 1, "distortion": slice(2, 2 + n), "symmetry": slice(2 + n, 4 + n),
                        "epsilon": 4 + n, "field": slice(5 + n, 5 + n + m),
                        "coefficients": slice(5 + n + m, 6 + n + m + RADIAL_TERMS),
                        "tip": slice(6 + n + m + RADIAL_TERMS, 8 + n + m + RADIAL_TERMS),
                        "asymmetry": slice(8 + n + m + RADIAL_TERMS, 8 + n + 2 * m + RADIAL_TERMS),
                        "asymmetry_coefficients": slice(8 + n + 2 * m + RADIAL_TERMS, 10 + n + 2 * m + RADIAL_TERMS)}

    def start(self, starts) -> np.ndarray:
        """Starting values from Part 1: f = EFL_mean, T from d turned by +omega, P the rest, K from the curve."""
        x = np.zeros(self.size)
        f = float(np.mean([result.efl_mm for result in starts]))
        x[0] = f
        d = np.array([result.center_image_mm for result in starts]) / f  # fiducial frame, ~ tan of the tip
        in_calibrator = np.einsum("jab,ja->jb", self.turn[:, :2, :2], d)  # R_z(+omega) d
        tip = in_calibrator.mean(axis=0)
        x[self.i_t:self.i_t + 2] = tip
        if self.separable:
            x[self.i_p:self.i_p + 2] = (d - np.einsum("jab,b->ja", self.turn[:, :2, :2], tip)).mean(axis=0)
        # K from the plates' averaged curves, referred to their EFL: Delta(rho) = rho sum K_i x^2i.
        rho = np.concatenate([result.efl_mm * result.t[-1] for result in starts])
        curve = np.concatenate([result.averaged_mm for result in starts])
        x2 = (rho / RHO_SCALE_MM) ** 2
        basis = np.stack([rho * x2**i for i in range(1, RADIAL_TERMS + 1)], axis=1)
        x[self.i_k:self.i_e] = np.linalg.lstsq(basis, curve, rcond=None)[0]
        return x

    def widen(self, narrow_x: np.ndarray) -> np.ndarray:
        """The solution of the radial model as a start of this one: e3 = e5 = 0 inserted."""
        return np.insert(narrow_x, self.i_e, np.zeros(self.i_t - self.i_e))

    def parts(self, X):
        """The parameters of a batch X (B, size) by name."""
        batch = X.shape[0]
        zeros = np.zeros((batch, 2), dtype=X.dtype)
        per_plate = np.zeros((batch, self.n_plates, 2), dtype=X.dtype)
        pointing = (X[:, self.i_c:self.i_z].reshape(batch, self.n_plates, 2) * self.u_center_mm
                    if self.n_pointing else per_plate)
        repeat = (X[:, self.i_w:self.i_h].reshape(batch, self.n_plates, 2) * self.u_tip_rad
                  if self.n_repeat else per_plate)
        beta = self.beta_file_rad + (X[:, self.i_z:] * self.u_beta_rad if self.n_angles else 0.0)
        dome = X[:, self.i_h:self.i_g] * self.flatness_mm if self.n_dome else np.zeros((batch, self.n_plates))
        if self.n_platen:  # one dome for every plate, on top of each plate's own
            dome = dome + X[:, self.i_g:self.i_c] * self.platen_mm
        tip = X[:, self.i_t:self.i_t + 2]
        return {"f": X[:, 0], "k": X[:, self.i_k:self.i_e], "e": X[:, self.i_e:self.i_t], "tip": tip,
                "tips": tip[:, None, :] + repeat, "repeat": repeat, "dome": dome,
                "deviation": X[:, self.i_p:self.i_p + 2] if self.separable else zeros,
                "pointing": pointing, "beta": np.broadcast_to(beta, (batch, len(self.beta_file_rad)))}

    def _chain(self, p):
        """v = R_P R_z(-omega) R_Tj u for every plate, T_j its own tip: (B, plates, 3, 3)."""
        tips = p["tips"]
        batch = tips.shape[0]
        own = rotation(tips.reshape(-1, 2)).reshape(batch, self.n_plates, 3, 3)
        return np.einsum("bij,pjk,bpkl->bpil", rotation(p["deviation"]), self.turn, own)

    def central_images(self, X) -> np.ndarray:
        """Each plate's central image as pointed, relative to the point of symmetry: (B, plates, 2)."""
        p = self.parts(X)
        return self._central(p, self._chain(p))

    @staticmethod
    def _central(p, chain) -> np.ndarray:
        axis = chain[..., 2]  # the central collimator's ray u0 = (0, 0, 1) on every plate
        return distort(p["f"][:, None, None] * axis[..., :2] / axis[..., 2:], p["k"], p["e"]) + p["pointing"]

    def ppa(self, X) -> np.ndarray:
        """The principal point of autocollimation relative to the point of symmetry: (B, 2)."""
        p = self.parts(X)
        return p["f"][:, None] * _tilted_axis(p["deviation"])

    def predicted_r_mm(self, X) -> np.ndarray:
        """r of every observation for each parameter vector of the batch: (B, n_r)."""
        p = self.parts(X)
        beta = p["beta"][:, self.collimator_index]
        u = np.stack([np.sin(beta) * self.cos_azimuth, np.sin(beta) * self.sin_azimuth, np.cos(beta)], axis=-1)
        chain = self._chain(p)
        v = np.einsum("bnij,bnj->bni", chain[:, self.plate_index], u)
        f = p["f"][:, None, None]
        images = distort(f * v[..., :2] / v[..., 2:], p["k"], p["e"])
        if self.n_dome or self.n_platen:
            # the emulsion's dome z = h (rho/f)^2 moves an image radially by -z tan beta' = -h rho^3 / f^3
            rho2 = (images * images).sum(axis=-1)
            images = images * (1.0 - p["dome"][:, self.plate_index] * rho2 / f[..., 0] ** 3)[..., None]
        offset = images - self._central(p, chain)[:, self.plate_index]
        return np.sqrt((offset * offset).sum(axis=-1))

    def residuals(self, X) -> np.ndarray:
        """Weighted residuals (model - observation) / u of the batch: r, then the pseudo-observations."""
        r = (self.predicted_r_mm(X) - self.r_obs_mm) / self.u_r_mm
        return np.concatenate([r, X[:, self.i_w:]], axis=1)

    def residuals_and_jacobian(self, x):
        """Residuals and their exact Jacobian by complex steps, in one batch of evaluations. Each r depends
        on one collimator's angle, and on one plate's pointing error, tip departure and dome: those columns
        are stepped together, a group at a time (Curtis, Powell and Reid), so the batch holds the few core
        parameters and a handful of groups rather than every parameter."""
        seeds, rows, columns, groups = self._jacobian_groups()
        X = np.tile(x.astype(complex), (1 + len(seeds), 1))
        X[1:] += 1j * _COMPLEX_STEP * seeds
        r = self.predicted_r_mm(X)
        derivative = r[1:].imag / (_COMPLEX_STEP * self.u_r_mm)  # (groups, n_r)
        jacobian = np.zeros((self.n_obs, self.size))
        jacobian[rows, columns] = derivative[groups, rows]
        # the pseudo-observations are the parameters themselves, in units of their u
        pseudo = np.arange(self.size - self.i_w)
        jacobian[self.n_r + pseudo, self.i_w + pseudo] = 1.0
        residuals = np.concatenate([(r[0].real - self.r_obs_mm) / self.u_r_mm, x[self.i_w:]])
        return residuals, jacobian

    def residuals_only(self, x) -> np.ndarray:
        return self.residuals(x[None, :])[0]

    def _jacobian_groups(self):
        """The complex steps (groups, size) and, for every nonzero of the r rows of the Jacobian, its row,
        column and group."""
        if getattr(self, "_groups", None) is not None:
            return self._groups
        n_r = self.n_r
        every = np.arange(n_r)
        seeds, rows, columns, groups = [], [], [], []

        def group(pairs):
            """A group of (column, the rows it moves)."""
            seed = np.zeros(self.size)
            for column, moved in pairs:
                seed[column] = 1.0
                rows.append(moved)
                columns.append(np.full(len(moved), column))
                groups.append(np.full(len(moved), len(seeds)))
            seeds.append(seed)

        for column in [*range(self.i_w), *range(self.i_g, self.i_c)]:  # f, K, e, T, P, the common dome: every r
            group([(column, every)])
        plates = [np.flatnonzero(self.plate_index == j) for j in range(self.n_plates)]
        for start, count, width in ((self.i_w, self.n_repeat, 2), (self.i_h, self.n_dome, 1),
                                    (self.i_c, self.n_pointing, 2)):
            for component in range(width if count else 0):
                group([(start + width * j + component, plates[j]) for j in range(self.n_plates)])
        if self.n_angles:
            group([(self.i_z + k, np.flatnonzero(self.collimator_index == k)) for k in range(self.n_angles)])
        self._groups = (np.array(seeds), np.concatenate(rows), np.concatenate(columns), np.concatenate(groups))
        return self._groups

    def certified(self, X, criterion: str) -> np.ndarray:
        """The certified figures of each parameter vector of the batch (real), as the columns of
        ``self.columns``: CFL, f, the distortion referred to the CFL at every nominal angle, the point
        of symmetry (x, y) relative to the PPA, |T| in radians, the distortion at every field angle,
        the coefficients K0..K3 of the polynomial in rho at the CFL, T's components (rad), the 2-theta
        term's amplitude 100 (e3 s^3 + e5 s^5) at every field angle (zero without it), and e3, e5."""
        p = self.parts(X)
        t = np.tan(np.radians(self.nominal_deg))
        f = p["f"][:, None]
        rho = f * t  # the untipped, undeviated camera's ideal image radius at the nominal angle
        curve = _radial_distortion(rho, p["k"])  # referred to f
        shift = cfl_shift_mm(curve, np.broadcast_to(t, curve.shape), criterion)
        distortion = curve + shift[:, None] * t
        ppa = f * _tilted_axis(p["deviation"])
        t_field = np.tan(np.radians(self.field_deg))
        at_field = _radial_distortion(f * t_field, p["k"]) + shift[:, None] * t_field
        # With rho_c = CFL tan beta and s = f / CFL: Delta r = (s - 1) rho_c + Delta(s rho_c), so
        # K0 = s - 1 and K_i = s^(2i+1) k_i / RHO_SCALE^(2i), exactly.
        s = f / (f - shift[:, None])
        powers = np.arange(1, RADIAL_TERMS + 1)
        higher = s ** (2 * powers + 1) * p["k"] / RHO_SCALE_MM ** (2 * powers)
        e = p["e"] if self.asymmetry else np.zeros((X.shape[0], len(ASYMMETRY_NAMES)))
        asymmetry = _radial_distortion(f * t_field, e)  # rho x^2 (e3 + e5 x^2) = 100 (e3 s^3 + e5 s^5)
        return np.column_stack([p["f"] - shift, p["f"], distortion, -ppa, np.hypot(*p["tip"].T), at_field,
                                s - 1.0, higher, p["tip"], asymmetry, e])


# sin(e)/e = sum (-s)^k / (2k+1)! and (1 - cos e)/e^2 = sum (-s)^k / (2k+2)!, s = e^2: eight terms reach
# double precision for any tip below several degrees.
_SIN_SERIES = tuple(1.0 / math.factorial(2 * k + 1) for k in range(8))
_COS_SERIES = tuple(1.0 / math.factorial(2 * k + 2) for k in range(8))


def rotation(tip) -> np.ndarray:
    """The rotation that takes +z toward azimuth psi by the angle e, for tip = e (cos psi, sin psi):
    (B, 2) -> (B, 3, 3). Rodrigues' formula R = I + a K + b K^2, K the cross-product matrix of the axis
    (-ay, ax, 0) times e, with a = sin(e)/e and b = (1 - cos e)/e^2 as power series in e^2, so that it is
    analytic at e = 0 and takes complex steps."""
    ax, ay = tip[:, 0], tip[:, 1]
    s = ax * ax + ay * ay
    a = np.zeros_like(s)
    b = np.zeros_like(s)
    for sin_term, cos_term in zip(reversed(_SIN_SERIES), reversed(_COS_SERIES)):  # Horner
        a = a * -s + sin_term
        b = b * -s + cos_term
    result = np.empty(tip.shape[:-1] + (3, 3), dtype=np.result_type(tip, float))
    bxy = -b * ax * ay
    result[:, 0, 0], result[:, 0, 1], result[:, 0, 2] = 1.0 - b * ax * ax, bxy, a * ax
    result[:, 1, 0], result[:, 1, 1], result[:, 1, 2] = bxy, 1.0 - b * ay * ay, a * ay
    result[:, 2, 0], result[:, 2, 1], result[:, 2, 2] = -a * ax, -a * ay, 1.0 - b * s
    return result


def _tilted_axis(tip) -> np.ndarray:
    """(tan e cos psi, tan e sin psi): where the rotated +z meets the plane z = 1."""
    axis = rotation(tip)[..., 2]
    return axis[:, :2] / axis[:, 2:]


def _radial_distortion(rho, k) -> np.ndarray:
    """Delta(rho) = rho (K1 x^2 + K2 x^4 + K3 x^6), x = rho / RHO_SCALE_MM."""
    x2 = (rho / RHO_SCALE_MM) ** 2
    factor = np.zeros_like(rho)
    for i in range(k.shape[-1] - 1, -1, -1):
        factor = (factor + k[:, i, None]) * x2
    return rho * factor


def distort(q, k, e=None) -> np.ndarray:
    """Ideal images q (B, ..., 2) moved radially about the point of symmetry: q (1 + Delta(rho, theta) / rho),
    Delta the radial polynomial plus, with e = (e3, e5), the 2-theta term 100 (e3 s^3 + e5 s^5) sin 2 theta,
    s = rho / 100: over rho it is 2 q_x q_y (e3 + e5 x^2) / 100^2, a polynomial in q (analytic, no square root)."""
    x2 = (q * q).sum(axis=-1) / RHO_SCALE_MM**2
    factor = np.zeros_like(x2)
    shape = (k.shape[0],) + (1,) * (x2.ndim - 1)
    for i in range(k.shape[-1] - 1, -1, -1):
        factor = (factor + k[:, i].reshape(shape)) * x2
    if e is not None and e.shape[-1]:
        factor = factor + 2.0 * q[..., 0] * q[..., 1] / RHO_SCALE_MM**2 * (
            e[:, 0].reshape(shape) + e[:, 1].reshape(shape) * x2)
    return q * (1.0 + factor)[..., None]


def _solve(model: _Model, start: np.ndarray):
    """The least-squares solution, with the Jacobian there. Tolerances near double
    precision: on noise-free data scipy's defaults stop micrometres early."""
    fit = optimize.least_squares(model.residuals_only, start, jac=lambda x: model.residuals_and_jacobian(x)[1],
                                 method="lm", x_scale="jac", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200)
    if fit.status <= 0 or not np.all(np.isfinite(fit.x)):
        raise ValueError("the adjustment did not converge: check the plates' orientations and r-tables")
    residuals, jacobian = model.residuals_and_jacobian(fit.x)
    return fit.x, residuals, jacobian


class _Propagation:
    """Every source's share of the covariance of figures g, from their sensitivity S = dg/dy to the weighted
    observations y (r, then the pseudo-observations), JCGM 100:

    - the adjustment's own sources (r random, tip repeatability, each plate's dome, pointing): S S', grown by
      sigma0^2 (Birge) when the residuals scatter more than the stated u allow; then with the fit's degrees of
      freedom;
    - stated inputs that the adjustment estimates but the residuals say nothing of (the calibrated angles,
      from the calibrator's certificate; the dome common to every plate): S S' at their stated size, never
      grown;
    - what r cannot see, each with its correlation structure: the comparator's scale and its temperature
      (one mode common to every r of every plate, and to the fiducial marks), the decentring bound (on
      the point of symmetry only);
    - where the plates disagree beyond their own uncertainties, the spread between them (a variance per
      figure, with the plates' degrees of freedom less one)."""

    ESTIMATED = ("r", "repeat", "flatness", "pointing")  # grown by the Birge ratio
    STATED = ("angles", "platen")  # never grown

    def __init__(self, model, uncertainties, scale, dof, method=METHOD):
        self.model, self.scale, self.dof = model, scale, dof
        n_r = model.n_r
        start = n_r
        self.rows = {}
        for name, count in (("repeat", model.n_repeat), ("flatness", model.n_dome), ("platen", model.n_platen),
                            ("pointing", model.n_pointing), ("angles", model.n_angles)):
            self.rows[name] = slice(start, start + count)
            start += count
        self.rows["r"] = slice(0, n_r)
        self.estimated = np.zeros(model.n_obs, dtype=bool)
        for name in self.ESTIMATED + (("angles",) if method == "2.0" else ()):
            self.estimated[self.rows[name]] = True
        r = model.r_obs_mm / model.u_r_mm
        self.temperature_ppm = abs(uncertainties["expansion_ppm_per_k"]) * uncertainties["u_temperature_c"]
        self.scale_ppm = uncertainties["scale_ppm"]
        self.shares = {"scale": r[:, None] * self.scale_ppm * 1e-6,
                       "temperature": r[:, None] * self.temperature_ppm * 1e-6}
        # decentring's radial part 3 r (P1 x + P2 y) is a tip's pattern: it moves the point of symmetry by
        # 3 f^2 P; the stated bound |P| <= b / rho_max^2 may be reached in any direction: an error of that size
        # in an unknown direction (uniform on the circle) has u = 3 f^2 |P|max / sqrt(2) per axis, the largest
        # of any distribution on the disc whose direction is unknown (uniform on the disc gives / 2)
        tan_max = math.tan(math.radians(float(model.nominal_deg[-1])))
        self.u_decentring_mm = (3.0 * uncertainties["decentring_mm"] / tan_max**2
                                / (2.0 if method == "2.0" else math.sqrt(2.0)))
        # the spread between plates, when budgeted (``_between_plates``): a variance per certified figure
        self.between = None
        self.between_dof = None
        self.within_scale, self.within_dof = scale, dof  # the Birge ratio of the figures with that spread

    def covariance(self, sensitivity, *, scale_extra=None, temperature_extra=None, symmetry_rows=(), scales=None,
                   between=None):
        """(covariance, the adjustment's own (growable) share unscaled, each source's variances) of the figures;
        ``scales`` a Birge ratio per figure (default: the adjustment's), ``between`` a variance per figure."""
        on_r = sensitivity[:, self.rows["r"]]
        parts = {name: (sensitivity[:, rows] ** 2).sum(axis=1) for name, rows in self.rows.items()}
        own, stated = sensitivity[:, self.estimated], sensitivity[:, ~self.estimated]
        adjustment = own @ own.T
        scales = np.full(len(sensitivity), self.scale) if scales is None else np.asarray(scales)
        common = {}
        for name, extra in (("scale", scale_extra), ("temperature", temperature_extra)):
            shift = (on_r @ self.shares[name])[:, 0]
            common[name] = shift + (0.0 if extra is None else extra)
        decentring = np.zeros(len(sensitivity))
        decentring[list(symmetry_rows)] = self.u_decentring_mm
        between = np.zeros(len(sensitivity)) if between is None else np.asarray(between)
        covariance = (np.outer(scales, scales) * adjustment + stated @ stated.T
                      + np.outer(common["scale"], common["scale"])
                      + np.outer(common["temperature"], common["temperature"]) + np.diag(decentring**2 + between))
        parts |= {"scale": common["scale"] ** 2, "temperature": common["temperature"] ** 2,
                  "decentring": decentring**2, "between": between,
                  "discrepancy": (scales**2 - 1.0) * np.diag(adjustment)}
        return covariance, adjustment, parts

    def own_variance(self, sensitivity) -> np.ndarray:
        """Each figure's variance from the adjustment's own (growable) sources alone, unscaled."""
        return (sensitivity[:, self.estimated] ** 2).sum(axis=1)

    def effective_dof(self, variance, adjustment_variance, scale=None, dof=None, between=0.0):
        """Welch-Satterthwaite: the Birge-grown share is estimated from the data (nu = the fit's dof), the spread
        between plates from the plates (nu = plates - 1); every other source, and the adjustment's share when
        sigma0 <= 1, has infinite degrees of freedom."""
        scale = self.scale if scale is None else scale
        dof = self.dof if dof is None else dof
        terms = 0.0
        if scale > 1.0 and dof > 0:
            terms += (scale**2 * adjustment_variance) ** 2 / dof
        if between > 0 and self.between_dof:
            terms += between**2 / self.between_dof
        if terms <= 0:
            return None
        return float(variance**2 / terms)

    def quantities(self, values, sensitivity, *, scales=None, dofs=None, between=None, **options):
        """The figures as Quantities, with their covariance, the adjustment's unscaled share and each
        source's variances."""
        covariance, adjustment, parts = self.covariance(sensitivity, scales=scales, between=between, **options)
        n = len(values)
        scales = np.full(n, self.scale) if scales is None else scales
        dofs = np.full(n, self.dof) if dofs is None else dofs
        between = np.zeros(n) if between is None else between
        result = [Quantity(float(v), float(math.sqrt(max(covariance[i, i], 0.0))),
                           self.effective_dof(covariance[i, i], adjustment[i, i], scales[i], dofs[i], between[i]))
                  for i, v in enumerate(values)]
        return result, covariance, adjustment, parts

    def region(self, covariance, adjustment, rows) -> dict:
        block = covariance[np.ix_(rows, rows)]
        dofs = [self.effective_dof(covariance[i, i], adjustment[i, i]) for i in rows]
        finite = [d for d in dofs if d is not None]
        return region_95(block, min(finite) if finite else None)


def _linearised(model, solution, criterion):
    """What the propagation needs of a solution: the covariance root R (cov = R R'), the gain
    d(theta)/d(weighted observation), the certified figures and their sensitivity to the observations."""
    x, _, jacobian = solution
    _, singular, vt = np.linalg.svd(jacobian, full_matrices=False)
    if singular[-1] <= singular[0] * 1e-12:
        raise ValueError("the plates do not determine the camera: the adjustment's normal equations are singular")
    covariance_root = vt.T / singular
    gain = covariance_root @ covariance_root.T @ jacobian.T
    values = model.certified(x[None, :], criterion)[0]
    sensitivity = _gradient(model, x, covariance_root, criterion) @ gain
    return covariance_root, gain, values, sensitivity


def _fit_statistics(model, residuals):
    """(dof, chi2, sigma0, p value, Birge ratio): a model check that passes leaves the stated (a priori)
    uncertainties, with infinite degrees of freedom; one that fails (p < 1 %) grows the adjustment's own share
    by the data's scatter, the Birge ratio sigma0, estimated with the fit's degrees of freedom (JCGM 100 G.4).
    Scaling whenever sigma0 > 1 would widen the intervals of every second calibration that agrees with its
    model."""
    dof = len(residuals) - model.size
    chi2 = float(residuals @ residuals)
    sigma0 = math.sqrt(chi2 / dof) if dof > 0 else float("nan")
    p_value = float(stats.chi2.sf(chi2, dof)) if dof > 0 else float("nan")
    scale = sigma0 if dof > 0 and p_value < 0.01 and sigma0 > 1.0 else 1.0
    return dof, chi2, sigma0, p_value, scale


# The certified figures that do not depend on a plate's orientation: what plates adjusted alone can be compared on.
_PLATE_INVARIANT = ("cfl", "f", "distortion", "field", "coefficients")


def _plate_invariant_rows(columns) -> list[int]:
    rows = []
    for name in _PLATE_INVARIANT:
        column = columns[name]
        rows += list(range(column.start, column.stop)) if isinstance(column, slice) else [column]
    return rows


def _between_plates(model, alone, values, sensitivity, propagation, uncertainties, criterion):
    """Each plate adjusted alone, compared with the others on the plate-invariant figures (CFL, distortion,
    coefficients): Cochran's Q on each, with each plate's own uncertainty less what every plate shares (the
    calibrated angles, the common dome, the scale), grown by the plates' pooled Birge ratio. Where Q on the
    CFL, the certificate's headline, rejects agreement at BETWEEN_PLATES_LEVEL, the spread between plates
    is estimated for every plate-invariant figure (DerSimonian-Laird tau^2, zero where Q <= plates - 1) and
    budgeted as its own line with the plates' degrees of freedom less one; those figures then take the
    plates' pooled Birge ratio (their scatter within the plates) in place of the adjustment's, which holds
    the spread too. Returns (the document's "between_plates", each plate's "alone", per-figure scales, dofs
    and between-plate variances, or None where nothing is budgeted)."""
    n = len(alone)
    failed = [(j, item) for j, (_, item) in enumerate(alone) if isinstance(item, str)]
    if failed:
        note = "; ".join(f"plate {j + 1} alone: {message}" for j, message in failed)
        return {"note": f"not compared: {note}"}, [None] * n, None
    per_plate = []
    for single, solution in alone:
        try:
            _, _, own_values, own_sensitivity = _linearised(single, solution, criterion)
        except ValueError as error:
            return {"note": f"not compared: {error}"}, [None] * n, None
        if own_values.shape != values.shape:
            return {"note": "not compared: the plates do not measure the same collimators"}, [None] * n, None
        dof, chi2, sigma0, p_value, scale = _fit_statistics(single, solution[1])
        own = _Propagation(single, uncertainties, scale, dof)
        figures = own.quantities(own_values, own_sensitivity)[0]
        per_plate.append({"values": own_values, "independent": own.own_variance(own_sensitivity), "chi2": chi2,
                          "dof": dof,
                          "sigma0": sigma0, "p_value": p_value, "figures": figures})
    pooled_chi2, pooled_dof = sum(p["chi2"] for p in per_plate), sum(p["dof"] for p in per_plate)
    within_sigma0 = math.sqrt(pooled_chi2 / pooled_dof) if pooled_dof > 0 else float("nan")
    within_p = float(stats.chi2.sf(pooled_chi2, pooled_dof)) if pooled_dof > 0 else float("nan")
    within_scale = within_sigma0 if pooled_dof > 0 and within_p < 0.01 and within_sigma0 > 1.0 else 1.0

    columns = model.columns
    invariant = _plate_invariant_rows(columns)
    level = BETWEEN_PLATES_LEVEL
    own_variance = within_scale**2 * propagation.own_variance(sensitivity)  # the joint figure's own
    statistics = {}
    for i in invariant:
        g = np.array([p["values"][i] for p in per_plate])
        v = within_scale**2 * np.array([p["independent"][i] for p in per_plate])
        if np.any(v <= 0):
            continue
        w = 1.0 / v
        s1, s2 = w.sum(), (w * w).sum()
        mean = float(w @ g / s1)
        q = float(w @ (g - mean) ** 2)
        tau2 = max(0.0, (q - (n - 1)) / (s1 - s2 / s1))
        statistics[i] = {"q": q, "p_value": float(stats.chi2.sf(q, n - 1)), "tau2": tau2,
                         "between": tau2 * float(((w / s1) ** 2).sum()), "g": g, "v": v}
    flagged = columns["cfl"] in statistics and statistics[columns["cfl"]]["p_value"] < level

    def en(i, j):
        """E_n of plate j against the certified figure: (g_j - g) / (2 sqrt(u_j^2 - u_g^2)), both with only
        what is the plates' own (the certified figure is their weighted mean, so its u is part of u_j)."""
        item = statistics.get(i)
        if item is None:
            return None
        difference = item["g"][j] - values[i]
        variance = item["v"][j] - own_variance[i]
        variance = variance if variance > 0 else item["v"][j]
        return float(difference / (2.0 * math.sqrt(variance)))

    i_cfl, distortion = columns["cfl"], range(columns["distortion"].start, columns["distortion"].stop)
    plates_alone = []
    for j, p in enumerate(per_plate):
        figures = p["figures"]
        plates_alone.append({
            "cfl_mm": figures[i_cfl].to_dict(),
            "epsilon_deg": figures[columns["epsilon"]].scaled(180.0 / math.pi).to_dict(),
            "distortion": [{"beta_deg": float(beta), "mm": figures[i].to_dict(), "en": en(i, j)}
                           for beta, i in zip(model.nominal_deg, distortion)],
            "sigma0": p["sigma0"], "dof": p["dof"], "p_value": p["p_value"],
            "en": {"cfl": en(i_cfl, j)},
        })
    document = {
        "test": "Cochran's Q of the plates adjusted alone, on the CFL",
        "level": level, "plates": n,
        "estimator": "DerSimonian-Laird", "dof": n - 1,
        "within_plates": {"sigma0": within_sigma0, "dof": pooled_dof, "p_value": within_p,
                          "uncertainty_scale": within_scale},
        "disagree": flagged, "budgeted": flagged,
        "cfl": _q_entry(statistics.get(i_cfl)),
        "distortion": [{"beta_deg": float(beta), **(_q_entry(statistics.get(i)) or {})}
                       for beta, i in zip(model.nominal_deg, distortion)],
        "note": None,
    }
    if not flagged:
        return document, plates_alone, None
    scales = np.full(len(values), propagation.scale)
    dofs = np.full(len(values), float(propagation.dof))
    between = np.zeros(len(values))
    for i in invariant:
        scales[i], dofs[i] = within_scale, pooled_dof
        if i in statistics:
            between[i] = statistics[i]["between"]
    return document, plates_alone, (scales, dofs, between)


def _q_entry(item):
    if item is None:
        return None
    return {"q": item["q"], "p_value": item["p_value"], "tau_mm": math.sqrt(item["tau2"]),
            "u_between_mm": math.sqrt(item["between"])}


def _snoop(model, residuals, jacobian, *, sigma0, dof, model_check_failed) -> tuple[dict, tuple, tuple]:
    """Data snooping (Baarda): the normalised residual of every measured r, w_i = e_i / sqrt(q_ii), e the
    weighted residuals and q_ii the diagonal of their cofactor matrix I - J (J'J)^-1 J'. With the stated
    variance (the model check passes) w is normal; where the check fails, the variance is the data's and
    the test is Pope's tau = w / sigma0, against the tau distribution of the fit's degrees of freedom.
    The largest is named when it passes the critical value of the per-reading level that makes the
    family-wise level OUTLIER_FAMILY_LEVEL (Sidak), then set aside and the rest tested again (linearised at
    the solution), up to OUTLIER_MAX_NAMED. A named reading stays in the adjustment: a person decides.
    Returns the test, the readings named and their rows."""
    n_r = model.n_r
    per_reading = 1.0 - (1.0 - OUTLIER_FAMILY_LEVEL) ** (1.0 / n_r)
    active = np.ones(len(residuals), dtype=bool)
    e = residuals.copy()
    named, rows_named, largest = [], [], None
    statistic_name = "tau (Pope)" if model_check_failed and dof > 1 else "w (Baarda)"
    for _ in range(OUTLIER_MAX_NAMED + 1):
        u = np.linalg.qr(jacobian[active])[0]  # J has full column rank (checked by the propagation)
        q = np.zeros(len(residuals))
        q[active] = 1.0 - (u * u).sum(axis=1)
        test_dof = int(active.sum()) - model.size
        rows = np.flatnonzero(active[:n_r] & (q[:n_r] > 1e-9))
        if not len(rows) or test_dof <= 1:
            break
        w = e[rows] / np.sqrt(q[rows])
        if statistic_name.startswith("tau"):
            sigma = math.sqrt(float(e[active] @ e[active]) / test_dof)
            t = stats.t.ppf(1.0 - per_reading / 2.0, test_dof - 1)
            critical = math.sqrt(test_dof) * t / math.sqrt(test_dof - 1 + t * t)
        else:
            sigma, critical = 1.0, float(stats.norm.ppf(1.0 - per_reading / 2.0))
        statistic, critical = w / sigma, float(critical)
        k = int(np.argmax(np.abs(statistic)))
        i = int(rows[k])
        entry = _reading(model, i, float(statistic[k]), float(e[i]) * model.u_r_mm, float(q[i]))
        if largest is None:
            largest = entry | {"critical_value": critical}
        if abs(statistic[k]) <= critical or len(named) >= OUTLIER_MAX_NAMED:
            break
        named.append(entry | {"critical_value": critical})
        rows_named.append(i)
        # set it aside; the others' residuals as the linearised adjustment without it gives them
        active[i] = False
        step = np.linalg.lstsq(jacobian[active], -e[active], rcond=None)[0]
        e = e + jacobian @ step
    test = {"statistic": statistic_name, "family_wise_level": OUTLIER_FAMILY_LEVEL,
            "level_per_reading": per_reading, "readings": n_r, "sigma": "stated" if statistic_name[0] == "w"
            else f"the data's (sigma0 = {sigma0:.2f}, {dof} degrees of freedom)",
            "largest": largest, "named": len(named),
            "statement": (f"each r's normalised residual against the critical value of a {per_reading:.2g} level, "
                          f"so that a calibration without a blunder names one with a probability of "
                          f"{OUTLIER_FAMILY_LEVEL:.0%} (Sidak over {n_r} readings)")}
    return test, tuple(named), tuple(rows_named)


def _reading(model, i, statistic, residual_mm, cofactor) -> dict:
    """A reading as the test names it: where it was read, its residual (model - measured), its estimated error
    (measured less what the other readings say it should be: -residual / q_ii, Baarda's), and its statistic."""
    bank, beta = model.labels[i]
    file, line = model.read_from[i]
    j = int(model.plate_index[i])
    return {"plate": j, "orientation_deg": model.orientations_deg[j], "file": file, "line": line, "bank": bank,
            "beta_deg": float(beta), "residual_mm": residual_mm, "error_mm": -residual_mm / cofactor,
            "w": statistic}


def _certify(model, solution, starts, *, cfl_criterion, fit_min_deg, uncertainties, fiducials, u_fiducial_mm,
             selection, alone=(), method=METHOD) -> CalibrationAdjustment:
    x, residuals, jacobian = solution
    covariance_root, gain, values, sensitivity = _linearised(model, solution, cfl_criterion)
    dof, chi2, sigma0, p_value, scale = _fit_statistics(model, residuals)
    propagation = _Propagation(model, uncertainties, scale, dof, method=method)
    columns = model.columns
    symmetry_rows = range(columns["symmetry"].start, columns["symmetry"].stop) if model.separable else ()
    between_plates, plates_alone, per_figure = None, [None] * model.n_plates, None
    if alone:
        between_plates, plates_alone, per_figure = _between_plates(model, alone, values, sensitivity, propagation,
                                                                   uncertainties, cfl_criterion)
    options = {} if per_figure is None else dict(zip(("scales", "dofs", "between"), per_figure))
    if per_figure is not None:
        propagation.between_dof = model.n_plates - 1
    figures, covariance, adjustment, parts = propagation.quantities(values, sensitivity, symmetry_rows=symmetry_rows,
                                                                    **options)

    def rows(name):
        return figures[columns[name]]

    n_angles = len(model.nominal_deg)
    i_last, i_pos = 1 + n_angles, columns["symmetry"].start
    sources = [
        ("comparator r (random)", uncertainties["u_r_mm"], "mm", "independent for every r", "r"),
        ("calibrated collimator angles (common to every plate)", uncertainties["u_beta_deg"], "deg",
         "one error per collimator, the same on every plate", "angles"),
        ("pointing of the central image", uncertainties["u_center_mm"], "mm", "per plate and coordinate",
         "pointing"),
        ("set-up tip repeatability (each plate's tip about the common one)", uncertainties["u_tip_repeat_deg"],
         "deg", "per plate and component (parameters with pseudo-observations)", "repeat"),
        ("comparator scale", uncertainties["scale_ppm"], "ppm", "one s for every r of every plate (and the marks)",
         "scale"),
        ("temperature (plate glass against the comparator's scale)", uncertainties["u_temperature_c"], "degC",
         f"a scale common to every plate: {uncertainties['expansion_ppm_per_k']:g} ppm/K x u(t)", "temperature"),
        ("plate flatness (emulsion dome h (rho/f)^2)", uncertainties["flatness_mm"], "mm",
         "one dome per plate, common to its images (parameters with pseudo-observations)", "flatness"),
        ("platen flatness (one dome h (rho/f)^2 common to every plate)", uncertainties["platen_flatness_mm"], "mm",
         "one dome for every plate of the calibration (a parameter with its pseudo-observation)", "platen"),
        ("lens decentring (not determined; stated bound on its profile)", uncertainties["decentring_mm"], "mm",
         "rectangular on a disc; the point of symmetry only", "decentring"),
    ]
    if method == "2.0":  # its budget had no common dome
        sources = [source for source in sources if source[-1] != "platen"]
    lines = [(name, value, unit, structure, None, parts[key]) for name, value, unit, structure, key in sources]
    within = between_plates["within_plates"] if per_figure is not None else None
    if scale > 1.0 or (within is not None and within["uncertainty_scale"] > 1.0):
        # The residuals scatter more than the stated u allow: the adjustment's own share (r, pointing, tip
        # repeatability, each plate's dome; never the stated external inputs) grows by sigma0^2 (the Birge
        # ratio), stated as the r scatter that it amounts to; estimated with the fit's dof.
        if within is None:
            name, structure, line_scale, line_dof = (
                f"model discrepancy (residuals beyond the stated u, sigma0 = {sigma0:.2f})",
                "the adjustment's own share grown by sigma0^2 (Birge ratio)", scale, dof)
        else:
            name = (f"model discrepancy (residuals beyond the stated u within the plates, sigma0 = "
                    f"{within['sigma0']:.2f}; {sigma0:.2f} over the plates for the point of symmetry and tip)")
            structure = ("the adjustment's own share grown by sigma0^2 (Birge ratio): the plates' pooled for the "
                         "CFL and distortion, the adjustment's for the rest")
            line_scale, line_dof = within["uncertainty_scale"], within["dof"]
        lines.append((name, uncertainties["u_r_mm"] * math.sqrt(max(line_scale**2 - 1.0, 0.0)), "mm", structure,
                      line_dof, parts["discrepancy"]))
    if per_figure is not None:
        lines.append(("reproducibility between plates (their spread beyond their own uncertainties, "
                      "DerSimonian-Laird)", (between_plates["cfl"] or {}).get("tau_mm", 0.0), "mm",
                      "one departure per plate, the same on all its images; estimated from the plates adjusted "
                      "alone", model.n_plates - 1, parts["between"]))
    budget = tuple(
        BudgetLine(source=name, standard_uncertainty=value, unit=unit, structure=structure, dof=line_dof,
                   cfl_mm=float(math.sqrt(part[0])), distortion_max_angle_mm=float(math.sqrt(part[i_last])),
                   point_of_symmetry_mm=float(math.sqrt(part[i_pos] + part[i_pos + 1])) if model.separable else None)
        for name, value, unit, structure, line_dof, part in lines
    )

    tip = x[model.i_t:model.i_t + 2]
    epsilon = figures[columns["epsilon"]].scaled(180.0 / math.pi)
    azimuth = azimuth_quantity = None
    if epsilon.value > AZIMUTH_MIN_SIGMAS * epsilon.standard_uncertainty:
        azimuth = math.degrees(math.atan2(tip[1], tip[0])) % 360.0
        # d psi = (-T_y dT_x + T_x dT_y) / |T|^2
        g = np.zeros(len(values))
        g[columns["tip"]] = np.array([-tip[1], tip[0]]) / (tip @ tip)
        variance, share = g @ covariance @ g, g @ adjustment @ g
        azimuth_quantity = Quantity(azimuth, math.degrees(math.sqrt(variance)),
                                    propagation.effective_dof(variance, share))

    coefficient_block = columns["coefficients"]
    coefficient_covariance = covariance[coefficient_block, coefficient_block]
    semi_diagonals = _semi_diagonals(model, residuals, jacobian, gain, sensitivity, values, propagation)
    fiducial_figures = None
    if any(item is not None for item in fiducials):
        fiducial_figures = _fiducial_figures(model, x, gain, propagation, fiducials, u_fiducial_mm=u_fiducial_mm)

    predicted = model.predicted_r_mm(x[None, :])[0]
    r_residuals = predicted - model.r_obs_mm
    parameters = model.parts(x[None, :])
    plates = []
    for j, orientation in enumerate(model.orientations_deg):
        mine = np.flatnonzero(model.plate_index == j)
        plates.append(PlateFit(
            orientation_deg=orientation,
            residual_rms_mm=float(np.sqrt(np.mean(r_residuals[mine] ** 2))),
            residuals=tuple((model.labels[i][0], float(model.labels[i][1]), float(r_residuals[i])) for i in mine),
            pointing_error_mm=tuple(float(v) for v in parameters["pointing"][0, j]),
            tip_departure_deg=tuple(float(math.degrees(v)) for v in parameters["repeat"][0, j]),
            dome_mm=float(parameters["dome"][0, j]),
            alone=plates_alone[j],
        ))
    other = next(name for name in CFL_CRITERIA if name != cfl_criterion)
    other_cfl = float(model.certified(x[None, :], other)[0][columns["cfl"]])
    apart = other_cfl - float(values[columns["cfl"]])
    other_criterion = {"criterion": other, "cfl_mm": other_cfl, "difference_mm": apart,
                       "statement": f"the same distortion curve gives a CFL {apart * 1000:+.1f} um from the certified "
                                    f"one by the {other} criterion: the CFL is a convention, not the lens's property"}
    outlier_test, outliers, _ = _snoop(model, residuals, jacobian, sigma0=sigma0, dof=dof,
                                    model_check_failed=dof > 0 and p_value < 0.01)
    # Type A: the scatter of the residuals of all plates pooled, as a standard deviation of one r
    reading_noise = {"stated_mm": uncertainties["u_r_mm"],
                     "type_a_mm": uncertainties["u_r_mm"] * sigma0 if dof > 0 else None, "type_a_dof": dof,
                     "basis": f"pooled residuals of the adjustment of {model.n_plates} plate(s) "
                              f"({model.n_r} r, {dof} degrees of freedom): u(r) x sigma0"}
    asymmetry = ()
    if model.asymmetry:
        asymmetry = tuple((float(beta), q) for beta, q in zip(model.field_deg, rows("asymmetry")))
        selection = selection | {"coefficients": {name: q.to_dict() for name, q in
                                                  zip(ASYMMETRY_NAMES, rows("asymmetry_coefficients"))}}
    return CalibrationAdjustment(
        cfl_criterion=cfl_criterion,
        fit_min_deg=float(fit_min_deg),
        inputs=dict(uncertainties),
        cfl_mm=figures[columns["cfl"]],
        principal_distance_mm=figures[columns["f"]],
        distortion=tuple((float(beta), q) for beta, q in zip(model.nominal_deg, rows("distortion"))),
        point_of_symmetry_mm=tuple(rows("symmetry")) if model.separable else None,
        point_of_symmetry_region=propagation.region(covariance, adjustment, list(symmetry_rows))
        if model.separable else None,
        epsilon_deg=epsilon,
        tipping_azimuth_deg=azimuth,
        tipping_azimuth=azimuth_quantity,
        separable=model.separable,
        sigma0=sigma0,
        dof=dof,
        chi2=chi2,
        p_value=p_value,
        uncertainty_scale=scale,
        budget=budget,
        plates=tuple(plates),
        radial_coefficients=tuple(float(k) for k in x[model.i_k:model.i_e]),
        distortion_at_angles=tuple((float(beta), q) for beta, q in zip(model.field_deg, rows("field"))),
        coefficients=tuple(rows("coefficients")) + (Quantity(0.0, 0.0),),
        coefficient_covariance=tuple(
            tuple(float(coefficient_covariance[i, j]) if i <= RADIAL_TERMS and j <= RADIAL_TERMS else 0.0
                  for j in range(RADIAL_TERMS + 2)) for i in range(RADIAL_TERMS + 2)),
        semi_diagonals=semi_diagonals,
        fiducials=fiducial_figures,
        model_selection=selection,
        asymmetry=asymmetry,
        reading_noise=reading_noise,
        between_plates=between_plates,
        outlier_test=outlier_test,
        outliers=outliers,
        other_criterion=other_criterion,
    )


def _semi_diagonals(model, residuals, jacobian, gain, sensitivity, values, propagation) -> tuple:
    """The distortion at the field angles along each semi-diagonal of the camera, as its images measured it,
    and their mean: the certified curve plus the 2-theta term at that azimuth (when used) plus that
    semi-diagonal's own departure from the model (its residuals r(measured) - r(model), interpolated in beta
    between its collimators, zero at the axis; the mean of the plates that put a bank there). Each is a linear
    function of the observations, so its uncertainty comes by the same propagation as the certified figures:
    S = D(beta; theta) - u_r sum c_i eps_i, with eps the weighted residuals, dS/dy = dD/dy - u_r c'(J gain - I)."""
    n_r = model.n_r
    field, asymmetry = model.columns["field"], model.columns["asymmetry"]
    azimuth = np.degrees(np.arctan2(model.sin_azimuth, model.cos_azimuth))
    camera_azimuth = np.round((azimuth - np.asarray(model.orientations_deg)[model.plate_index]) % 360.0, 6) % 360.0
    nominal = np.array([label[1] for label in model.labels])
    lines = {}  # camera azimuth -> (n_field, n_r) coefficients c, and who measured it
    for a in sorted(set(camera_azimuth)):
        mine = np.flatnonzero(camera_azimuth == a)
        plates = sorted(set(model.plate_index[mine]))
        c = np.zeros((len(model.field_deg), n_r))
        for j in plates:
            rows = [i for i in mine if model.plate_index[i] == j]
            rows.sort(key=lambda i: nominal[i])
            angles = np.array([0.0] + [nominal[i] for i in rows])
            for k, beta in enumerate(model.field_deg):
                # linear interpolation of the residual in beta, 0 at the axis
                upper = min(int(np.searchsorted(angles, beta)), len(angles) - 1)
                lower = max(upper - 1, 0)
                span = angles[upper] - angles[lower]
                weight_upper = 1.0 if span == 0 else (beta - angles[lower]) / span
                for index, weight in ((upper, weight_upper), (lower, 1.0 - weight_upper)):
                    if index > 0 and weight:
                        c[k, rows[index - 1]] += weight / len(plates)
        banks = [{"orientation_deg": model.orientations_deg[j],
                  "bank": next(model.labels[i][0] for i in mine if model.plate_index[i] == j)} for j in plates]
        lines[a] = (c, banks)
    # d(eps) / d(weighted observation) for the r rows: J gain - I
    d_eps = jacobian[:n_r] @ gain
    d_eps[:, :n_r] -= np.eye(n_r)

    def figure(c, sin_2theta):
        value = values[field] + sin_2theta * values[asymmetry] - model.u_r_mm * (c @ residuals[:n_r])
        rows = sensitivity[field] + sin_2theta * sensitivity[asymmetry] - model.u_r_mm * (c @ d_eps)
        quantities, *_ = propagation.quantities(value, rows)
        return [{"beta_deg": float(beta), "mm": q.to_dict()} for beta, q in zip(model.field_deg, quantities)]

    entries = [{"azimuth_deg": float(a), "measured_by": banks, "certified": model.asymmetry,
                "distortion": figure(c, math.sin(math.radians(2 * a)) if model.asymmetry else 0.0)}
               for a, (c, banks) in lines.items()]
    mean = sum(c for c, _ in lines.values()) / len(lines)
    entries.append({"azimuth_deg": None, "measured_by": "mean of the semi-diagonals", "certified": False,
                    "distortion": figure(mean, 0.0)})
    return tuple(entries)


def _plate_fiducials(coordinates: dict, central_model_mm=None) -> dict:
    """One plate's figures from its marks' comparator coordinates {name: (..., 2)}: the angle between the
    lines, the marks in the fiducial frame, their distances and, with a central image and the model's
    central image relative to the point of symmetry, the point of symmetry there. A batch of coordinates
    (perturbed copies) gives a batch of figures."""
    frame = fiducial_frame(coordinates)
    figures = {"angle": np.asarray(frame.angle_between_lines_deg)[..., None], "centre": frame.centre}
    marks = {name: frame.to_frame(point) for name, point in coordinates.items() if name != CENTRAL}
    figures |= marks
    pairs = mark_distances({name: point.reshape(-1, 2)[0] for name, point in marks.items()})
    for a, b, _ in pairs:
        figures[("distance", a, b)] = np.hypot(*np.moveaxis(marks[a] - marks[b], -1, 0))[..., None]
    if CENTRAL in coordinates and central_model_mm is not None:
        figures["symmetry"] = frame.to_frame(coordinates[CENTRAL]) - central_model_mm
    return figures


def _perturbed(coordinates: dict) -> tuple[dict, list[str]]:
    """The plate's coordinates as one batch: row 0 as measured, then each mark's x and y moved by +- a
    step (rows 1 + 4k .. 4 + 4k), then every coordinate scaled by 1 + 1e-6 and 1 - 1e-6 (the last two)."""
    marks = [name for name in coordinates if name != CENTRAL]
    rows = 1 + 4 * len(marks) + 2
    batch = {name: np.tile(np.asarray(point, dtype=float), (rows, 1)) for name, point in coordinates.items()}
    for k, name in enumerate(marks):
        for axis in range(2):
            batch[name][1 + 4 * k + 2 * axis, axis] += _MARK_STEP_MM
            batch[name][2 + 4 * k + 2 * axis, axis] -= _MARK_STEP_MM
    for name in batch:
        batch[name][-2] *= 1 + 1e-6
        batch[name][-1] *= 1 - 1e-6
    return batch, marks


class _PlateMarks:
    """The figures of the plates' fiducial files and what the marks' pointing and the comparator's scale
    do to them: per plate its figures, their mark-pointing variance (central differences on each mark
    coordinate, u_fiducial_mm each, independent; the central image's own pointing error is the adjustment's,
    not a mark's) and their change per ppm of scale (every comparator coordinate scaled, the central image's
    too). Every figure of the calibration is the mean of the plates that have it."""

    def __init__(self, files, central_models, *, u_fiducial_mm, scale_ppm, temperature_ppm, r_factor=1.0):
        self.scale_ppm, self.temperature_ppm = scale_ppm, temperature_ppm
        self.plates = []
        for item, central in zip(files, central_models):
            # the marks were read on the comparator of the r: the same correction to 20 degC
            coordinates = {name: point * r_factor for name, point in item.coordinates().items()}
            batch, marks = _perturbed(coordinates)
            computed = _plate_fiducials(batch, central)
            figures = {key: value[0] for key, value in computed.items()}
            variance = {}
            for key, value in computed.items():
                plus, minus = value[1:1 + 4 * len(marks):2], value[2:2 + 4 * len(marks):2]
                variance[key] = (((plus - minus) / (2 * _MARK_STEP_MM) * u_fiducial_mm) ** 2).sum(axis=0)
            per_ppm = {key: (value[-2] - value[-1]) / 2 for key, value in computed.items()}
            self.plates.append((figures, variance, per_ppm))

    def mean_of(self, key):
        """The figure's mean over the plates that have it, its mark-pointing variance and its change per ppm."""
        having = [(figures[key], variance[key], per_ppm[key]) for figures, variance, per_ppm in self.plates
                  if key in figures]
        n = len(having)
        return sum(v for v, _, _ in having) / n, sum(m for _, m, _ in having) / n**2, sum(p for _, _, p in having) / n

    def quantities(self, key) -> list[Quantity]:
        """A figure of the marks alone: pointing, scale and temperature; infinite degrees of freedom."""
        value, mark_variance, ppm = self.mean_of(key)
        common = (ppm * self.scale_ppm) ** 2 + (ppm * self.temperature_ppm) ** 2
        return [Quantity(float(v), float(math.sqrt(max(m + c, 0.0)))) for v, m, c in zip(value, mark_variance, common)]

    def keys(self):
        return {key for figures, _, _ in self.plates for key in figures}

    def frame_figures(self) -> dict:
        """The angle between the lines, the marks in the frame and their distances, each with its uncertainty."""
        keys = self.keys()
        order = COLLIMATION_MARKS + CORNER_MARKS
        names = sorted((key for key in keys if isinstance(key, str) and key in order), key=order.index)
        distances = sorted((key for key in keys if isinstance(key, tuple)),
                           key=lambda key: (order.index(key[1]) > 3, order.index(key[1]), order.index(key[2])))
        marks = {name: self.quantities(name) for name in names}
        return {
            "angle_between_lines_deg": self.quantities("angle")[0].to_dict(),
            "marks": [{"name": name, "x_mm": x_q.value, "y_mm": y_q.value, "x": x_q.to_dict(), "y": y_q.to_dict()}
                      for name, (x_q, y_q) in marks.items()],
            "distances": [{"from": a, "to": b, "mm": q.value, "quantity": q.to_dict()}
                          for (_, a, b), q in ((key, self.quantities(key)[0]) for key in distances)],
        }


def fiducial_marks(files, *, u_fiducial_mm: float = 0.001, scale_ppm: float = 0.0) -> dict:
    """The fiducial frame's figures of plates' fiducial files alone (no adjustment): the angle between the
    lines, every mark in the frame and the distances between marks, each the mean of the plates with its
    uncertainty (mark pointing u_fiducial_mm per coordinate, the comparator's scale)."""
    return _PlateMarks(files, [None] * len(files), u_fiducial_mm=u_fiducial_mm, scale_ppm=scale_ppm,
                       temperature_ppm=0.0).frame_figures()


def _fiducial_figures(model, x, gain, propagation, fiducials, *, u_fiducial_mm) -> dict:
    """The "fiducials" of the document: the plates' fiducial frames, the marks, their distances, the
    point of symmetry and (with two orientations) the PPA in them, each with its uncertainty. Every figure
    is a mean over the plates that have it. The positions' variance: the adjustment's share (its parameters'
    covariance, through the model's central image and PPA, grown by the Birge ratio like every figure),
    the comparator's scale and temperature (on r and on the marks together), the decentring bound (the
    point of symmetry), and the pointing of the marks."""
    X = np.tile(x.astype(complex), (model.size, 1))
    X[np.arange(model.size), np.arange(model.size)] += 1j * _COMPLEX_STEP
    central = model.central_images(x[None, :])[0]
    d_central = model.central_images(X).imag / _COMPLEX_STEP  # (parameters, plates, 2)
    ppa_rel = model.ppa(x[None, :])[0]
    d_ppa = model.ppa(X).imag / _COMPLEX_STEP  # (parameters, 2)

    used = [j for j, item in enumerate(fiducials) if item is not None]
    plates = _PlateMarks([fiducials[j] for j in used], [central[j] for j in used], u_fiducial_mm=u_fiducial_mm,
                         scale_ppm=propagation.scale_ppm, temperature_ppm=propagation.temperature_ppm,
                         r_factor=model.r_factor)
    with_central = [j for j, (figures, _, _) in zip(used, plates.plates) if "symmetry" in figures]
    per_plate = [{
        "orientation_deg": model.orientations_deg[j],
        "centre_mm": [float(v) for v in figures["centre"]],
        "angle_between_lines_deg": float(figures["angle"][0]),
        "ppa_mm": dict(zip("xy", (float(v) for v in figures["symmetry"] + ppa_rel)))
        if "symmetry" in figures and model.separable else None,
    } for j, (figures, _, _) in zip(used, plates.plates)]

    def positions(offset, d_offset, symmetry_rows):
        """Mean over the plates of (central image in the frame - model central image) + offset, with its region."""
        if not with_central:
            return None
        symmetry, mark_variance, ppm = plates.mean_of("symmetry")
        d_mean = -np.mean(d_central[:, with_central], axis=1) + d_offset  # (parameters, 2)
        quantities, covariance, adjustment, _ = propagation.quantities(
            symmetry + offset, d_mean.T @ gain, scale_extra=ppm * propagation.scale_ppm,
            temperature_extra=ppm * propagation.temperature_ppm, symmetry_rows=symmetry_rows)
        covariance = covariance + np.diag(mark_variance)
        quantities = [Quantity(q.value, float(math.sqrt(covariance[i, i])),
                               propagation.effective_dof(covariance[i, i], adjustment[i, i]))
                      for i, q in enumerate(quantities)]
        return {**{axis: q.to_dict() for axis, q in zip("xy", quantities)},
                "region_95": propagation.region(covariance, adjustment, [0, 1])}

    # the PPA in the fiducial frame is where the untipped camera's axis meets the plate: the decentring,
    # which moves the point of symmetry against the deviation P, leaves it where it is
    ppa = positions(ppa_rel, d_ppa, ()) if model.separable else None
    symmetry = positions(np.zeros(2), np.zeros_like(d_ppa), (0, 1))
    return {
        "frame": FIDUCIAL_FRAME,
        "u_fiducial_mm": u_fiducial_mm,
        "plates_used": len(used),
        **plates.frame_figures(),
        "ppa_mm": ppa,
        "ppa_determined": model.separable,
        "ppa_statement": None if model.separable else (
            "not determined: with one orientation the camera's deviation is not told from the set-up's tip; "
            "the point of symmetry is given in the fiducial frame"),
        # kept for documents before 2.0: the PPA stated apart from the point of symmetry
        "ppa_separate_from_symmetry": model.separable,
        "point_of_symmetry_mm": symmetry,
        "plates": per_plate,
    }


def _gradient(model, x, covariance_root, criterion) -> np.ndarray:
    """d(certified figure) / d(parameter) by central differences, a thousandth of a
    standard deviation wide: the balanced CFL is piecewise linear, not differentiable."""
    width = 1e-3 * np.sqrt((covariance_root**2).sum(axis=1))
    steps = np.diag(np.where(width > 0, width, 1e-9))
    # Only f, K, e, T and P enter the certified figures.
    used = slice(0, model.i_w)
    plus = model.certified(x + steps[used], criterion)
    minus = model.certified(x - steps[used], criterion)
    gradient = np.zeros((plus.shape[1], model.size))
    gradient[:, used] = ((plus - minus) / (2 * np.diag(steps)[used])[:, None]).T
    return gradient


def _angle_apart_deg(a: float, b: float) -> float:
    difference = (a - b) % 360.0
    return min(difference, 360.0 - difference)
