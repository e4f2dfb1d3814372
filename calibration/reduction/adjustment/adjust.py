"""adjust_calibration: Part 1's starting values, the model chosen, the plates alone, the certified figures."""

from ..coefficients import USUAL_FIELD_ANGLES_DEG
from ..focal_length import DEFAULT_CFL_CRITERION, DEFAULT_FIT_MIN_DEG
from ..inputs import Calibrator
from ..plate import reduce_plate
from .between_plates import adjust_alone
from .certify import certify
from .document import CalibrationAdjustment
from .options import METHOD, Options
from .selection import choose_model


def adjust_calibration(calibrator: Calibrator, plates, *, cfl_criterion: str = DEFAULT_CFL_CRITERION,
                       fit_min_deg: float = DEFAULT_FIT_MIN_DEG, u_r_mm: float = 0.002, u_beta_deg: float = 1.0 / 3600,
                       u_center_mm: float = 0.001, scale_ppm: float = 0.0, flatness_mm: float = 0.0,
                       platen_flatness_mm: float = 0.0, u_tip_repeat_deg: float = 0.0, temperature_c: float = 20.0,
                       u_temperature_c: float = 0.0, expansion_ppm_per_k: float = 0.0, decentring_mm: float = 0.0,
                       asymmetry: str = "test", field_angles_deg=USUAL_FIELD_ANGLES_DEG, fiducials=None,
                       u_fiducial_mm: float = 0.001, method: str = METHOD) -> CalibrationAdjustment:
    """Adjust every plate of a calibration at once and certify its figures (METHOD.md part 2).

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
    u_r_mm, u_beta_deg, u_center_mm, u_tip_repeat_deg, scale_ppm : float
        Standard uncertainties of one measured r (random; at least 1e-6 mm: it weighs every r), of each
        calibrated angle (deg), of pointing each central image (per coordinate), of each plate's own set-up
        tip about the common T (deg, per component) and of the comparator's scale (ppm; one for every r).
    flatness_mm, platen_flatness_mm : float
        Of each plate's emulsion dome h_j, z_j = h_j (rho / f)^2 (every image moved radially by -z_j tan beta),
        and of one dome common to every plate (the platen), which reaches the CFL at full size like K1.
    temperature_c, u_temperature_c, expansion_ppm_per_k : float
        The plates' temperature on the comparator, its uncertainty, and the plate glass's expansion less the
        scale's (ppm/K): every r corrected to 20 degC by 1 - alpha (t - 20), alpha u(t) a scale common to all.
    decentring_mm : float
        A bound on the decentring profile sqrt(P1^2 + P2^2) rho^2 at the largest angle: r-tables do not see it.
    asymmetry : {"test", "always", "never"}
        The 2-theta term 100 (e3 s^3 + e5 s^5) sin 2 theta: where the F test of nested models asks for it at
        the 1 % level ("test"), always or never.
    field_angles_deg : sequence of float
        Where the distortion is stated besides the nominal angles (none beyond the calibrator's largest).
    fiducials, u_fiducial_mm : list of (FiducialFile or None), optional; float
        Each plate's fiducial file (``read_fiducials``) in the order of ``plates``, for the fiducial frame's
        figures, and the standard uncertainty of pointing a mark, per coordinate (mm).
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
        No plates, an unknown choice, an input out of range, or a calibration the adjustment cannot determine.
    """
    return _adjust(calibrator, plates, fiducials, Options(
        cfl_criterion=cfl_criterion, fit_min_deg=fit_min_deg, u_r_mm=u_r_mm, u_beta_deg=u_beta_deg,
        u_center_mm=u_center_mm, scale_ppm=scale_ppm, flatness_mm=flatness_mm, platen_flatness_mm=platen_flatness_mm,
        u_tip_repeat_deg=u_tip_repeat_deg, temperature_c=temperature_c, u_temperature_c=u_temperature_c,
        expansion_ppm_per_k=expansion_ppm_per_k, decentring_mm=decentring_mm, asymmetry=asymmetry,
        field_angles_deg=field_angles_deg, u_fiducial_mm=u_fiducial_mm, method=method))


def _adjust(calibrator, plates, fiducials, options: Options) -> CalibrationAdjustment:
    """Part 1 on each plate (the starting values), the distortion model chosen, each plate adjusted alone
    (with two plates or more, but in method 2.0), and the certified figures of the chosen model."""
    plates = [(float(orientation), list(tables)) for orientation, tables in plates]
    if not plates:
        raise ValueError("a calibration needs at least one plate")
    starts = [reduce_plate(calibrator, tables, orientation_deg=orientation, fit_min_deg=options.fit_min_deg,
                           cfl_criterion=options.cfl_criterion) for orientation, tables in plates]
    fiducials = list(fiducials) if fiducials is not None else [None] * len(plates)
    if len(fiducials) != len(plates):
        raise ValueError(f"{len(fiducials)} fiducial entries for {len(plates)} plates; give one per plate (or None)")
    model, solution, selection = choose_model(calibrator, plates, starts, options)
    alone = []
    if len(plates) >= 2 and options.method != "2.0":
        alone = adjust_alone(calibrator, plates, starts, options, model.asymmetry)
    return certify(model, solution, options, fiducials=fiducials, selection=selection, alone=alone)
