"""The numerical core: the NBS multicollimator reduction (Washer 1956).

Plain numpy, never Django: the web application imports this package, this
package imports nothing of it. ``../shared/METHOD.md`` (copied into the
repository as ``docs/METHOD.md``) is its contract.
"""

from .errors import CalibratorError, ReductionInputError, RTableError
from .focal_length import CFL_CRITERIA
from .inputs import Bank, Calibrator, Collimator, RTable
from .plate import DiameterResult, PlateResult, reduce_plate
from .readers import MAX_FILE_BYTES, read_calibrator, read_rtable
from .uncertainty import Uncertainty, monte_carlo

__all__ = [
    "CFL_CRITERIA",
    "MAX_FILE_BYTES",
    "Bank",
    "Calibrator",
    "CalibratorError",
    "Collimator",
    "DiameterResult",
    "PlateResult",
    "RTable",
    "RTableError",
    "ReductionInputError",
    "Uncertainty",
    "monte_carlo",
    "read_calibrator",
    "read_rtable",
    "reduce_plate",
]

# Stored with every reduction, so a result can be traced to the code that made it.
REDUCER_VERSION = "1.0.0"
