"""The certified figures of a calibration as returned (CalibrationAdjustment) and serialised."""

from dataclasses import dataclass

import numpy as np

from ..coefficients import COEFFICIENT_NAMES, COEFFICIENT_UNITS
from .budget import BudgetLine
from .geometry import RHO_SCALE_MM
from .model import RADIAL_TERMS
from .quantities import COVERAGE_PROBABILITY, Z_95, Quantity
from .solve import MODEL_CHECK_LEVEL

METHOD_NAME = ("weighted least-squares adjustment of all plates, linear propagation (JCGM 100), "
               "k from the effective degrees of freedom (Welch-Satterthwaite)")
# Where the basis of every expanded uncertainty is stated.
EXPANDED_BASIS = ("U = k u, k the Student t factor for a coverage probability of 95 % at the effective degrees "
                  "of freedom (Welch-Satterthwaite, JCGM 100 G.4); 1.960 where they are infinite")
DECENTRING_STATEMENT = ("not determined from radial r-tables: its radial part, 3 (P1 x + P2 y) rho, moves the "
                        "images like a tip and so the point of symmetry by 3 P f^2; budgeted from the stated bound")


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
        return self.p_value < MODEL_CHECK_LEVEL

    @property
    def asymmetry_used(self) -> bool:
        return bool(self.asymmetry)

    def to_dict(self) -> dict:
        """The document of ``manage.py certify --json``: every figure with its uncertainty, and how it came."""
        pos = self.point_of_symmetry_mm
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
                            "level": MODEL_CHECK_LEVEL},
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
            "coefficients": self._coefficients_document(),
            "fiducials": self.fiducials,
        }

    def _coefficients_document(self) -> dict:
        """The polynomial's coefficients, their covariance and correlation (K0..K3), and the conventions."""
        names = COEFFICIENT_NAMES[:RADIAL_TERMS + 1]
        covariance = np.array(self.coefficient_covariance)[:RADIAL_TERMS + 1, :RADIAL_TERMS + 1]
        sd = np.sqrt(np.diag(covariance))
        correlation = covariance / np.outer(sd, sd) if np.all(sd > 0) else np.eye(len(names))
        return {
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
        }
