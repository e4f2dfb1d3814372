"""From the chosen model's solution to the certified figures, their budget and the plates' fits."""

import math

import numpy as np

from ..focal_length import CFL_CRITERIA
from .between_plates import compare_plates
from .budget import BudgetLine
from .document import CalibrationAdjustment, PlateFit
from .marks import fiducial_document
from .model import ASYMMETRY_NAMES, RADIAL_TERMS
from .options import METHOD
from .outliers import snoop
from .propagation import Propagation
from .quantities import Quantity
from .semi_diagonals import semi_diagonal_figures
from .solve import fit_statistics, linearised

# |T| below this many standard uncertainties has no meaningful azimuth.
AZIMUTH_MIN_SIGMAS = 2.0


def certify(model, solution, starts, *, cfl_criterion, fit_min_deg, uncertainties, fiducials, u_fiducial_mm,
             selection, alone=(), method=METHOD) -> CalibrationAdjustment:
    x, residuals, jacobian = solution
    covariance_root, gain, values, sensitivity = linearised(model, solution, cfl_criterion)
    dof, chi2, sigma0, p_value, scale = fit_statistics(model, residuals)
    propagation = Propagation(model, uncertainties, scale, dof, method=method)
    columns = model.columns
    symmetry_rows = range(columns["symmetry"].start, columns["symmetry"].stop) if model.separable else ()
    between_plates, plates_alone, per_figure = None, [None] * model.n_plates, None
    if alone:
        between_plates, plates_alone, per_figure = compare_plates(model, alone, values, sensitivity, propagation,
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
    semi_diagonals = semi_diagonal_figures(model, residuals, jacobian, gain, sensitivity, values, propagation)
    fiducial_figures = None
    if any(item is not None for item in fiducials):
        fiducial_figures = fiducial_document(model, x, gain, propagation, fiducials, u_fiducial_mm=u_fiducial_mm)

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
    outlier_test, outliers, _ = snoop(model, residuals, jacobian, sigma0=sigma0, dof=dof,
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
