"""The numerical core: the NBS multicollimator reduction (Washer 1956) and the
calibration adjustment of all plates (METHOD.md part 2).

Plain numpy and scipy, never Django: the web application imports this package, this
package imports nothing of it. ``../shared/METHOD.md`` (copied into the
repository as ``docs/METHOD.md``) is its contract.
"""

from .adjustment import ASYMMETRY_CHOICES, CalibrationAdjustment, Quantity, adjust_calibration, fiducial_marks
from .errors import CalibratorError, FiducialError, ReductionInputError, RTableError
from .fiducials import FiducialFile, FiducialFrame, fiducial_frame
from .focal_length import (
    CFL_CRITERIA,
    CFL_CRITERION_LABELS,
    DEFAULT_CFL_CRITERION,
    DEFAULT_FIT_MIN_DEG,
    MAX_FIT_MIN_DEG,
)
from .inputs import Bank, Calibrator, Collimator, RTable
from .plate import DiameterResult, PlateResult, reduce_plate, semi_diagonal_distortion
from .readers import (
    MAX_FILE_BYTES,
    MAX_FILES_PER_UPLOAD,
    is_fiducial_file,
    read_calibrator,
    read_fiducials,
    read_plate_file,
    read_rtable,
    tabular_format,
)
from .resolving import Reading, awar, check_readings

__all__ = [
    "ASYMMETRY_CHOICES",
    "CFL_CRITERIA",
    "CFL_CRITERION_LABELS",
    "DEFAULT_CFL_CRITERION",
    "DEFAULT_FIT_MIN_DEG",
    "MAX_FIT_MIN_DEG",
    "MAX_FILE_BYTES",
    "MAX_FILES_PER_UPLOAD",
    "Bank",
    "CalibrationAdjustment",
    "Calibrator",
    "CalibratorError",
    "Collimator",
    "FiducialError",
    "FiducialFile",
    "FiducialFrame",
    "DiameterResult",
    "PlateResult",
    "RTable",
    "RTableError",
    "Reading",
    "Quantity",
    "ReductionInputError",
    "adjust_calibration",
    "awar",
    "check_readings",
    "fiducial_frame",
    "fiducial_marks",
    "is_fiducial_file",
    "read_calibrator",
    "read_fiducials",
    "read_plate_file",
    "read_rtable",
    "tabular_format",
    "reduce_plate",
    "semi_diagonal_distortion",
]

# Stored with every reduction, so a result can be traced to the code that made it.
REDUCER_VERSION = "1.0.0"
