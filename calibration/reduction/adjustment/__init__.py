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

One topic per module: the model (``model``, ``geometry``), the solve
(``solve``), the propagation and budget (``quantities``, ``propagation``,
``budget``), the choice of model and the blunder test (``selection``,
``outliers``), the plates adjusted alone (``between_plates``), the figures
(``semi_diagonals``, ``marks``, ``certify``) and the document (``document``);
``adjust`` runs them with the inputs that ``options`` checks.
"""

from .adjust import adjust_calibration
from .between_plates import BETWEEN_PLATES_LEVEL
from .budget import BudgetLine
from .certify import AZIMUTH_MIN_SIGMAS
from .document import DECENTRING_STATEMENT, EXPANDED_BASIS, METHOD_NAME, CalibrationAdjustment, PlateFit
from .geometry import RHO_SCALE_MM, distort, rotation
from .marks import FIDUCIAL_FRAME, fiducial_marks
from .model import ASYMMETRY_NAMES, ORIENTATION_SLACK_DEG, RADIAL_TERMS
from .options import METHOD, METHODS
from .outliers import OUTLIER_FAMILY_LEVEL, OUTLIER_MAX_NAMED
from .quantities import CHI2_2_95, COVERAGE_PROBABILITY, Z_95, Quantity, coverage_factor, region_95
from .selection import ASYMMETRY_CHOICES, MODEL_TEST_LEVEL

__all__ = [
    "ADJUSTMENT_VERSION",
    "ASYMMETRY_CHOICES",
    "ASYMMETRY_NAMES",
    "AZIMUTH_MIN_SIGMAS",
    "BETWEEN_PLATES_LEVEL",
    "CHI2_2_95",
    "COVERAGE_PROBABILITY",
    "DECENTRING_STATEMENT",
    "EXPANDED_BASIS",
    "FIDUCIAL_FRAME",
    "METHOD",
    "METHODS",
    "METHOD_NAME",
    "MODEL_TEST_LEVEL",
    "ORIENTATION_SLACK_DEG",
    "OUTLIER_FAMILY_LEVEL",
    "OUTLIER_MAX_NAMED",
    "RADIAL_TERMS",
    "RHO_SCALE_MM",
    "Z_95",
    "BudgetLine",
    "CalibrationAdjustment",
    "PlateFit",
    "Quantity",
    "adjust_calibration",
    "coverage_factor",
    "distort",
    "fiducial_marks",
    "region_95",
    "rotation",
]

# Stored with every evaluation, so a certified figure can be traced to the code that made it.
# 1.1: distortion at the field angles, coefficients; 1.2: fiducials; 2.0: the 2-theta term and its test,
# tip repeatability, per-plate dome, temperature, decentring bound, k from effective degrees of freedom.
# 2.1: a dome common to every plate, the Birge ratio never scales stated external inputs, the spread
# between plates, blunders named.
ADJUSTMENT_VERSION = "2.1.0"
