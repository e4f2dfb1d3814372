"""Which distortion model: the F test of the 2-theta term against the radial model."""

import math

import numpy as np
from scipy import stats

from .geometry import angle_apart_deg
from .model import ASYMMETRY_NAMES, RADIAL_TERMS, Model
from .outliers import snoop
from .solve import solve

# "test": the 2-theta term is used when the F test of nested models asks for it at this level.
ASYMMETRY_CHOICES = ("test", "always", "never")
MODEL_TEST_LEVEL = 0.01


def choose_model(calibrator, plates, starts, options):
    """The radial model, solved from Part 1's starting values, or the one with the 2-theta term where
    ``options.asymmetry`` says so: always, or where the F test asks for it ("test"). Returns the model, its
    solution and the document's "selection": which terms, the test that chose them, what the orientations
    tell of a 2-theta pattern."""
    model = Model(calibrator, plates, options, asymmetry=False)
    solution = solve(model, model.start(starts))
    selection = {"radial_terms": RADIAL_TERMS, "asymmetry": options.asymmetry, "test": None}
    if options.asymmetry != "never":
        wider, wide_solution, selection["test"] = _test_asymmetry(calibrator, plates, options, model, solution)
        if wide_solution is not None and (options.asymmetry == "always" or selection["test"]["rejects_radial"]):
            model, solution = wider, wide_solution
    selection["asymmetry_used"] = model.asymmetry
    selection["terms"] = ["K1", "K2", "K3"] + (list(ASYMMETRY_NAMES) if model.asymmetry else [])
    selection["orientation_note"] = _asymmetry_frame_note(model)
    return model, solution, selection


def _test_asymmetry(calibrator, plates, options, radial, radial_solution):
    """The model with the 2-theta term, its solution (None where it has none) and the test of it against the
    radial model, or the note of why it is not testable. Readings gone wrong in the radial model are set aside
    for the test: one blunder on a diagonal bank must not pass for the lens's diameters differing."""
    _, named_radial, set_aside = snoop(radial, radial_solution[1], radial_solution[2])
    wider = Model(calibrator, plates, options, asymmetry=True)
    if not wider.asymmetry_observable:
        return wider, None, {"note": "not testable: no bank lies near a diagonal (sin 2 theta = 0)"}
    try:
        wide_solution = solve(wider, wider.widen(radial_solution[0]))
    except ValueError as error:  # the radial model stands; say why the wider one does not
        return wider, None, {"note": f"not testable: {error}"}
    test = _nested_test(radial, radial_solution, wider, wide_solution, set_aside)
    test["readings_set_aside"] = list(named_radial)
    return wider, wide_solution, test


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
    if len(doubled) >= 2 and any(angle_apart_deg(a, b) > 1.0 for a in doubled for b in doubled):
        return ("the plates' orientations differ by other than 0 or 180 degrees: a 2-theta pattern fixed to "
                "the camera is told from one fixed to the calibrator (modelled as the lens's)")
    which = "with one orientation" if not model.separable else "with plates at 0 and 180 degrees only"
    return (f"{which}, a 2-theta pattern cannot be told camera-fixed (the lens) from calibrator-fixed (the "
            "collimators): it is stated as the lens's; plates at 90 degrees tell them apart")
