"""The Monte Carlo uncertainty of a stored reduction, evaluated once and kept."""

from django.conf import settings
from django.db import IntegrityError, transaction

from calibration import reduction as core
from calibration.selectors import core_calibrator, core_rtable
from reports.models import UncertaintyEvaluation

SEED = 1956


def plate_uncertainty(reduction) -> dict:
    """The standard uncertainties of a reduction's key figures (Uncertainty.to_dict)."""
    inputs = {"u_r_mm": settings.LAB_U_R_MM, "u_beta_deg": settings.LAB_U_BETA_DEG,
              "draws": settings.LAB_MC_DRAWS, "seed": SEED}
    stored = UncertaintyEvaluation.objects.filter(reduction=reduction, **inputs).first()
    if stored is not None:
        return stored.result
    calibrator = core_calibrator(reduction.configuration)
    tables = [core_rtable(rtable, calibrator) for rtable in reduction.rtables.all()]
    result = core.monte_carlo(
        calibrator, tables, orientation_deg=reduction.orientation_deg, fit_min_deg=reduction.fit_min_deg,
        cfl_criterion=reduction.cfl_criterion, **inputs,
    ).to_dict()
    try:
        with transaction.atomic():
            UncertaintyEvaluation.objects.create(reduction=reduction, result=result, **inputs)
    except IntegrityError:
        pass  # evaluated at the same moment elsewhere: the same inputs and seed give the same result
    return result
