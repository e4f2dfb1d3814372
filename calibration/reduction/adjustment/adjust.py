"""adjust_calibration: starting values, the model chosen, the plates alone, the certified figures."""

import math

from ..coefficients import USUAL_FIELD_ANGLES_DEG
from ..focal_length import CFL_CRITERIA, DEFAULT_CFL_CRITERION, DEFAULT_FIT_MIN_DEG
from ..inputs import Calibrator
from ..plate import reduce_plate
from .certify import certify
from .document import CalibrationAdjustment
from .model import ASYMMETRY_NAMES, RADIAL_TERMS, Model
from .options import METHOD, METHODS, PLAUSIBLE_MAX
from .outliers import snoop
from .selection import ASYMMETRY_CHOICES, asymmetry_frame_note, nested_test
from .solve import fit_statistics, solve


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
        if value > PLAUSIBLE_MAX[name]:
            raise ValueError(f"{name} must be at most {PLAUSIBLE_MAX[name]:g} (a standard uncertainty of this "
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
    model = Model(calibrator, plates, asymmetry=False, **options)
    solution = solve(model, model.start(starts))
    selection = {"radial_terms": RADIAL_TERMS, "asymmetry": asymmetry, "test": None}
    if asymmetry != "never":
        # readings gone wrong in the radial model are set aside for the test of the 2-theta term: one blunder on
        # a diagonal bank must not pass for the lens's diameters differing
        dof0, _, sigma0_radial, p_radial, _ = fit_statistics(model, solution[1])
        _, named_radial, set_aside = snoop(model, solution[1], solution[2], sigma0=sigma0_radial, dof=dof0,
                                            model_check_failed=dof0 > 0 and p_radial < 0.01)
        wider = Model(calibrator, plates, asymmetry=True, **options)
        if not wider.asymmetry_observable:
            selection["test"] = {"note": "not testable: no bank lies near a diagonal (sin 2 theta = 0)"}
        else:
            try:
                wide_solution = solve(wider, wider.widen(solution[0]))
            except ValueError as error:  # the radial model stands; say why the wider one does not
                selection["test"] = {"note": f"not testable: {error}"}
            else:
                test = nested_test(model, solution, wider, wide_solution, set_aside)
                test["readings_set_aside"] = list(named_radial)
                selection["test"] = test
                if asymmetry == "always" or test["rejects_radial"]:
                    model, solution = wider, wide_solution
    selection["asymmetry_used"] = model.asymmetry
    selection["terms"] = ["K1", "K2", "K3"] + (list(ASYMMETRY_NAMES) if model.asymmetry else [])
    selection["orientation_note"] = asymmetry_frame_note(model)
    uncertainties |= {"temperature_c": temperature_c, "expansion_ppm_per_k": expansion_ppm_per_k,
                      "asymmetry": asymmetry}
    alone = []
    if len(plates) >= 2 and method != "2.0":  # each plate adjusted alone, with the model the calibration chose
        for plate, start in zip(plates, starts):
            single = Model(calibrator, [plate], asymmetry=model.asymmetry, **options)
            try:
                alone.append((single, solve(single, single.start([start]))))
            except ValueError as error:
                alone.append((single, str(error)))
    return certify(model, solution, starts, cfl_criterion=cfl_criterion, fit_min_deg=fit_min_deg,
                    uncertainties=uncertainties, fiducials=fiducials, u_fiducial_mm=u_fiducial_mm,
                    selection=selection, alone=alone, method=method)
