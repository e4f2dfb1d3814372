"""The certified figures of a calibration: the adjustment of all its plates
(METHOD.md part 2), evaluated once per set of inputs and kept.

What a certificate certifies comes from here; each plate's Washer reduction
stays its first look and supporting tables.
"""

import hashlib
import json

from django.conf import settings

from calibration import reduction as core
from calibration.certificates import NotCertifiable
from calibration.models import CertifiedEvaluation, FiducialFile
from calibration.reduction.adjustment import ADJUSTMENT_VERSION, METHOD
from calibration.reduction.adjustment.stated import BY_NAME, CONFIGURATION, INPUTS, LABORATORY, stated_by
from calibration.selectors import (
    active_fiducial_file,
    calibration_summary,
    certificate_in_force,
    core_calibrator,
    core_fiducials,
    core_rtable,
)

# (input of the adjustment, laboratory setting) of the inputs a configuration states (the core declares each)
UNCERTAINTY_INPUTS = tuple((spec.name, spec.setting) for spec in stated_by(CONFIGURATION))
# Inputs that evaluations before adjustment 2.0 did not have: what those evaluations were computed with.
BEFORE_2_0 = {"u_tip_repeat_deg": 0.0, "u_temperature_c": 0.0, "expansion_ppm_per_k": 0.0, "decentring_mm": 0.0,
              "temperature_c": 20.0, "asymmetry": "never"}
# Laboratory settings the adjustment reads besides the configuration's uncertainties.
LAB_INPUTS = tuple((spec.name, spec.setting) for spec in stated_by(LABORATORY))
# How a certificate names each input, and its unit.
INPUT_LABELS = {spec.name: (spec.label, spec.unit) for spec in INPUTS}
# The inputs a comparator's calibration certificate states: (input of the adjustment, field of the certificate).
COMPARATOR_INPUTS = tuple((spec.name, spec.comparator_field) for spec in INPUTS if spec.comparator_field)


def _inputs_and_origins(configuration, comparator_certificate=None):
    """(input, value, origin) of every uncertainty input, by the one rule of precedence: what the comparator's
    certificate in force states ("comparator"), else the configuration's own value ("configuration"), else the
    laboratory's setting (its name)."""
    stated_by_comparator = dict(COMPARATOR_INPUTS)
    for name, setting in UNCERTAINTY_INPUTS:
        field = stated_by_comparator.get(name)
        if comparator_certificate is not None and field and getattr(comparator_certificate, field) is not None:
            yield name, getattr(comparator_certificate, field), "comparator"
        elif getattr(configuration, name) is not None:
            yield name, getattr(configuration, name), "configuration"
        else:
            yield name, getattr(settings, setting), setting


def uncertainty_inputs(configuration, comparator_certificate=None) -> dict:
    """The standard uncertainties for a configuration: what the comparator's certificate in force states,
    else the configuration's own, else the laboratory's."""
    return {name: float(value) for name, value, _ in _inputs_and_origins(configuration, comparator_certificate)}


def expansion_stated(calibration) -> bool:
    """Whether the expansion of the plate glass less the comparator's scale is stated for the calibration: by
    its configuration, or by the laboratory's LAB_EXPANSION_PPM_PER_K set on purpose (not its default 0)."""
    certificate = certificate_in_force(calibration.comparator, calibration.calibrated_on)
    origin = next(origin for name, _, origin in _inputs_and_origins(calibration.configuration, certificate)
                  if name == "expansion_ppm_per_k")
    return origin != "LAB_EXPANSION_PPM_PER_K" or settings.LAB_EXPANSION_STATED


def uncertainty_sources(calibration) -> list[dict]:
    """Where each input of the budget comes from, named for the certificate: {input, label, unit, value,
    source, evidence}; evidence is the certificate, study or document (with its date) that the value rests on,
    or None: a comparator's certificate in force, the configuration's traceability with its date, the camera's
    recorded evidence for its platen, the laboratory's LAB_UNCERTAINTY_EVIDENCE for its settings."""
    configuration = calibration.configuration
    certificate = certificate_in_force(calibration.comparator, calibration.calibrated_on)
    named = {"configuration": f"calibrator {configuration.calibrator.serial}, configuration "
                              f"{configuration.file_name}"}
    if certificate is not None:
        named["comparator"] = f"comparator {calibration.comparator}"
    platen, origin = platen_flatness(calibration.camera)
    named["camera"] = f"camera {calibration.camera.serial}'s recorded platen flatness"
    evidence = {"camera": calibration.camera.platen_flatness_evidence.strip() or None,
                "comparator": None if certificate is None else (
                    f"{certificate.issuer} certificate {certificate.number} of {certificate.calibrated_on:%Y-%m-%d}"),
                "configuration": (f"{configuration.traceability.strip()} ({configuration.calibrated_on:%Y-%m-%d})"
                                  if configuration.traceability.strip() and configuration.calibrated_on else None)}
    rows = []
    inputs = [*_inputs_and_origins(configuration, certificate), ("platen_flatness_mm", platen, origin),
              *((name, getattr(settings, setting), setting) for name, setting in LAB_INPUTS)]
    for name, value, where in inputs:
        rows.append({"input": name, "label": INPUT_LABELS[name][0], "unit": INPUT_LABELS[name][1],
                     "value": float(value), "source": named.get(where, f"the laboratory's stated value ({where})"),
                     "evidence": evidence[where] if where in evidence else
                     (settings.LAB_UNCERTAINTY_EVIDENCE.get(name) or None)})
    return rows


def platen_flatness(camera) -> tuple[float, str]:
    """u of the dome common to every plate: the camera's recorded platen flatness ("camera"), else the
    laboratory's setting (its name)."""
    if camera.platen_flatness_mm is not None:
        return float(camera.platen_flatness_mm), "camera"
    setting = BY_NAME["platen_flatness_mm"].setting
    return float(getattr(settings, setting)), setting


def certified_figures(calibration) -> dict:
    """The document of ``adjust_calibration(...).to_dict()`` for the calibration's plates as
    they are now, each plate's entry with its label. A read: the stored evaluation when
    there is one, else computed and not stored (pages and the API never write; the service
    ``calibration.services.certified_evaluation`` stores it)."""
    return certified_figures_and_key(calibration)[0]


def certified_figures_and_key(calibration) -> tuple[dict, str]:
    """``certified_figures`` and the inputs key of the evaluation it is (what a decision on it names)."""
    plates, inputs, _, key = evaluation_inputs(calibration)
    # one computation per instance and inputs: the page, its readiness list and its panel ask in one request
    memo = calibration.__dict__.setdefault("_certified_figures", {})
    if key not in memo:
        stored = stored_evaluation(calibration, key)
        memo[key] = stored.result if stored is not None else adjusted_figures(calibration, plates, inputs)
    return memo[key], key


def stored_evaluation(calibration, key: str) -> CertifiedEvaluation | None:
    return CertifiedEvaluation.objects.filter(calibration=calibration, inputs_key=key).first()


def evaluation_inputs(calibration):
    """The plates (plate, reduction, r-tables), the adjustment's inputs, what the result depends on and its key."""
    summary = calibration_summary(calibration)
    if not summary.plates:
        raise NotCertifiable("the calibration has no plates yet")
    for item in summary.plates:
        if item.reduction is None:
            raise NotCertifiable(f"plate {item.plate.label} has no reduction yet")
        if item.reduction.configuration_id != calibration.configuration_id:
            raise NotCertifiable(f"plate {item.plate.label} was reduced on another calibrator configuration "
                                 "than the calibration's; reduce it again")
    inputs = {
        "cfl_criterion": calibration.cfl_criterion,
        "fit_min_deg": calibration.fit_min_deg,
        # the temperature recorded for the calibration (r corrected to 20 degC); not recorded: 20, uncorrected
        "temperature_c": float(calibration.temperature_c) if calibration.temperature_c is not None else 20.0,
        "asymmetry": "test",
        **uncertainty_inputs(calibration.configuration,
                             certificate_in_force(calibration.comparator, calibration.calibrated_on)),
        "platen_flatness_mm": platen_flatness(calibration.camera)[0],
        "field_angles_deg": [float(a) for a in settings.LAB_FIELD_ANGLES_DEG],
        **{name: float(getattr(settings, setting)) for name, setting in LAB_INPUTS},
    }
    plates = [(item.plate, item.reduction, list(item.reduction.rtables.order_by("diameter")),
               active_fiducial_file(item.plate)) for item in summary.plates]
    key_material = {
        "version": [core.REDUCER_VERSION, ADJUSTMENT_VERSION],
        "configuration": [calibration.configuration_id, calibration.configuration.sha256],
        # per plate: label, reduction, orientation, r-tables, and its fiducial file (id, sha256) or None
        "plates": [[plate.label, reduction.pk, reduction.orientation_deg, [r.sha256 for r in rtables],
                    None if fiducials is None else [fiducials.pk, fiducials.sha256]]
                   for plate, reduction, rtables, fiducials in plates],
        **inputs,
    }
    key = hashlib.sha256(json.dumps(key_material, sort_keys=True).encode()).hexdigest()
    return plates, inputs, key_material, key


def adjusted_figures(calibration, plates, inputs) -> dict:
    try:
        return adjust(calibration.configuration, [(plate.label, reduction, rtables, fiducials)
                                                  for plate, reduction, rtables, fiducials in plates], inputs)
    except ValueError as error:  # RTableError is a ValueError too
        raise NotCertifiable(str(error)) from None


def adjust(configuration, plates, inputs: dict) -> dict:
    """The adjustment document of plates given as (label, reduction, r-tables, fiducial file or None),
    with the parameters and uncertainties of ``inputs``; each plate's entry carries its label."""
    names = ("cfl_criterion", "fit_min_deg", "temperature_c", "asymmetry", *dict(UNCERTAINTY_INPUTS))
    parameters = {name: inputs[name] if name in inputs else BEFORE_2_0[name] for name in names}
    parameters["field_angles_deg"] = inputs.get("field_angles_deg", ())  # absent from evaluations before 1.1
    for name, setting in LAB_INPUTS:  # absent from evaluations before 1.2: then the setting of the day
        parameters[name] = float(inputs.get(name, getattr(settings, setting)))
    parameters["platen_flatness_mm"] = float(inputs.get("platen_flatness_mm", 0.0))  # from 2.1
    parameters["method"] = method_of(inputs)
    calibrator = core_calibrator(configuration)  # read once, for every plate
    result = core.adjust_calibration(
        calibrator, [(reduction.orientation_deg, [core_rtable(r, calibrator) for r in rtables])
                     for _, reduction, rtables, _ in plates],
        fiducials=[core_fiducials(fiducials) for *_, fiducials in plates], **parameters,
    ).to_dict()
    result["plates"] = [{"label": label, **fit} for (label, *_), fit in zip(plates, result["plates"])]
    if result["fiducials"] is not None:
        labels = [label for label, *_, fiducials in plates if fiducials is not None]
        result["fiducials"]["plates"] = [{"label": label, **entry}
                                         for label, entry in zip(labels, result["fiducials"]["plates"])]
    return result


def method_of(inputs: dict) -> str:
    """The adjustment's method of an evaluation's inputs: an issued certificate is reproduced by the method it
    was made with (its key names the adjustment's version; inputs without one are new)."""
    version = inputs.get("version", [None, ADJUSTMENT_VERSION])[1]
    major, minor = (int(part) for part in version.split(".")[:2])
    return "2.0" if (major, minor) < (2, 1) else METHOD


def stated_fiducial_file(entry) -> FiducialFile | None:
    """The fiducial file an evaluation's plate entry names (None before 1.2, or without one)."""
    if len(entry) < 5 or entry[4] is None:
        return None
    return FiducialFile.objects.get(pk=entry[4][0])
