"""From the chosen model's solution to the certified figures, their budget and the plates' fits."""

import math

import numpy as np

from ..focal_length import CFL_CRITERIA
from .between_plates import compare_plates
from .budget import budget
from .document import CalibrationAdjustment, PlateFit
from .marks import fiducial_document
from .model import ASYMMETRY_NAMES, RADIAL_TERMS
from .outliers import snoop
from .propagation import Propagation
from .quantities import Quantity
from .semi_diagonals import semi_diagonal_figures
from .solve import fit_statistics, linearised

# |T| below this many standard uncertainties has no meaningful azimuth.
AZIMUTH_MIN_SIGMAS = 2.0


def certify(model, solution, options, *, fiducials, selection, alone=()) -> CalibrationAdjustment:
    """The certified figures of the chosen model's solution, each with its uncertainty by the propagation (the
    spread between plates budgeted where the plates adjusted alone disagree), and how they were obtained: the
    model check, the budget, each plate's fit, the blunder test, the semi-diagonals and the fiducial frame."""
    x, residuals, jacobian = solution
    gain, values, sensitivity = linearised(model, solution, options.cfl_criterion)
    dof, chi2, sigma0, p_value, scale = fit_statistics(model, residuals)
    propagation = Propagation(model, options, scale, dof)
    between_plates, plates_alone, per_figure = None, [None] * model.n_plates, None
    if alone:
        between_plates, plates_alone, per_figure = compare_plates(model, alone, values, sensitivity, propagation,
                                                                  options)
    propagated = _propagate(model, propagation, values, sensitivity, per_figure)
    outlier_test, outliers, _ = snoop(model, residuals, jacobian)
    asymmetry, selection = _asymmetry(model, propagated[0], selection)
    return CalibrationAdjustment(
        cfl_criterion=options.cfl_criterion,
        fit_min_deg=float(options.fit_min_deg),
        inputs=options.inputs(),
        **_figures(model, x, propagation, propagated),
        separable=model.separable,
        sigma0=sigma0,
        dof=dof,
        chi2=chi2,
        p_value=p_value,
        uncertainty_scale=scale,
        budget=budget(model, options, propagated[3], (sigma0, scale, dof),
                      between_plates if per_figure is not None else None),
        plates=_plate_fits(model, x, plates_alone),
        semi_diagonals=semi_diagonal_figures(model, residuals, jacobian, gain, sensitivity, values, propagation),
        fiducials=fiducial_document(model, x, gain, propagation, fiducials, u_fiducial_mm=options.u_fiducial_mm)
        if any(item is not None for item in fiducials) else None,
        model_selection=selection,
        asymmetry=asymmetry,
        reading_noise=_reading_noise(model, options.u_r_mm, sigma0, dof),
        between_plates=between_plates,
        outlier_test=outlier_test,
        outliers=outliers,
        other_criterion=_other_criterion(model, x, values, options.cfl_criterion),
    )


def _propagate(model, propagation, values, sensitivity, per_figure):
    """The certified figures as Quantities, with their covariance, the adjustment's own share and each source's
    variances; where the spread between plates is budgeted, with each figure's Birge ratio, dof and spread."""
    if per_figure is None:
        return propagation.quantities(values, sensitivity, symmetry_rows=model.symmetry_rows)
    propagation.between_dof = model.n_plates - 1
    scales, dofs, between = per_figure
    return propagation.quantities(values, sensitivity, symmetry_rows=model.symmetry_rows, scales=scales, dofs=dofs,
                                  between=between)


def _figures(model, x, propagation, propagated) -> dict:
    """The certified figures among the fields of a CalibrationAdjustment: CFL, f, the distortion, the point
    of symmetry and its region, the tip, the coefficients and their covariance."""
    figures, covariance, adjustment, _ = propagated
    columns = model.columns

    def rows(name):
        return figures[columns[name]]

    epsilon = figures[columns["epsilon"]].scaled(180.0 / math.pi)
    azimuth, azimuth_quantity = _tipping_azimuth(model, x, epsilon, covariance, adjustment, propagation)
    block = columns["coefficients"]
    coefficient_covariance = covariance[block, block]
    return {
        "cfl_mm": figures[columns["cfl"]],
        "principal_distance_mm": figures[columns["f"]],
        "distortion": tuple((float(beta), q) for beta, q in zip(model.nominal_deg, rows("distortion"))),
        "point_of_symmetry_mm": tuple(rows("symmetry")) if model.separable else None,
        "point_of_symmetry_region": propagation.region(covariance, adjustment, list(model.symmetry_rows))
        if model.separable else None,
        "epsilon_deg": epsilon,
        "tipping_azimuth_deg": azimuth,
        "tipping_azimuth": azimuth_quantity,
        "radial_coefficients": tuple(float(k) for k in x[model.i_k:model.i_e]),
        "distortion_at_angles": tuple((float(beta), q) for beta, q in zip(model.field_deg, rows("field"))),
        # K0..K3 as adjusted, and K4 = 0: the model has three radial terms
        "coefficients": tuple(rows("coefficients")) + (Quantity(0.0, 0.0),),
        "coefficient_covariance": tuple(
            tuple(float(coefficient_covariance[i, j]) if i <= RADIAL_TERMS and j <= RADIAL_TERMS else 0.0
                  for j in range(RADIAL_TERMS + 2)) for i in range(RADIAL_TERMS + 2)),
    }


def _tipping_azimuth(model, x, epsilon, covariance, adjustment, propagation):
    """The azimuth of T (degrees, calibrator frame) and its Quantity, both None where |T| is below
    AZIMUTH_MIN_SIGMAS standard uncertainties: d psi = (-T_y dT_x + T_x dT_y) / |T|^2."""
    if not epsilon.value > AZIMUTH_MIN_SIGMAS * epsilon.standard_uncertainty:
        return None, None
    tip = x[model.i_t:model.i_t + 2]
    azimuth = math.degrees(math.atan2(tip[1], tip[0])) % 360.0
    g = np.zeros(len(covariance))
    g[model.columns["tip"]] = np.array([-tip[1], tip[0]]) / (tip @ tip)
    variance, share = g @ covariance @ g, g @ adjustment @ g
    return azimuth, Quantity(azimuth, math.degrees(math.sqrt(variance)), propagation.effective_dof(variance, share))


def _asymmetry(model, figures, selection):
    """The 2-theta term's amplitude at the field angles, and the selection with its coefficients, where the
    model has the term; else () and the selection as it was."""
    if not model.asymmetry:
        return (), selection
    columns = model.columns
    amplitude = tuple((float(beta), q) for beta, q in zip(model.field_deg, figures[columns["asymmetry"]]))
    coefficients = {name: q.to_dict() for name, q in zip(ASYMMETRY_NAMES, figures[columns["asymmetry_coefficients"]])}
    return amplitude, selection | {"coefficients": coefficients}


def _plate_fits(model, x, plates_alone) -> tuple[PlateFit, ...]:
    """How each plate sits in the adjustment: its residuals, its pointing error, tip departure and dome as
    adjusted, and the plate adjusted alone."""
    r_residuals = model.predicted_r_mm(x[None, :])[0] - model.r_obs_mm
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
    return tuple(plates)


def _other_criterion(model, x, values, criterion) -> dict:
    """The CFL by the other criterion, from the same distortion curve: the CFL is a convention."""
    other = next(name for name in CFL_CRITERIA if name != criterion)
    other_cfl = float(model.certified(x[None, :], other)[0][model.columns["cfl"]])
    apart = other_cfl - float(values[model.columns["cfl"]])
    return {"criterion": other, "cfl_mm": other_cfl, "difference_mm": apart,
            "statement": f"the same distortion curve gives a CFL {apart * 1000:+.1f} um from the certified "
                         f"one by the {other} criterion: the CFL is a convention, not the lens's property"}


def _reading_noise(model, u_r_mm, sigma0, dof) -> dict:
    """u(r) stated, and its Type A estimate: the scatter of the residuals of all plates pooled, as a standard
    deviation of one r."""
    return {"stated_mm": u_r_mm, "type_a_mm": u_r_mm * sigma0 if dof > 0 else None, "type_a_dof": dof,
            "basis": f"pooled residuals of the adjustment of {model.n_plates} plate(s) "
                     f"({model.n_r} r, {dof} degrees of freedom): u(r) x sigma0"}
