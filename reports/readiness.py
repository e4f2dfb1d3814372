"""Readiness: what stands between a calibration and its certificate, computed in one place.

A checklist of items, each blocking or advisory, with its reason and how to
fix it (ISO/IEC 17025 7.7: the validity of results before release). Submit,
Accept and Issue refuse while a blocking item stands (reports/services.py);
the calibration page and ``GET /api/v1/calibrations/{id}/`` show the list.
"""

from dataclasses import asdict, dataclass

import numpy as np
from django.conf import settings
from django.utils import timezone

from calibration.models import Calibration, ModelCheckDecision
from calibration.selectors import (
    active_fiducial_file,
    active_rtables,
    calibration_summary,
    certificate_in_force,
    core_calibrator,
    core_rtable,
    format_size_mm,
    model_check_decision,
    named_readings,
    swapped,
)
from common import storage
from common.numbers import minus
from reports import signing_keys
from reports.abilities import lab_country_problem
from reports.certification import NotCertifiable, certified_figures_and_key, expansion_stated, uncertainty_sources


@dataclass(frozen=True)
class Item:
    key: str
    blocking: bool
    reason: str
    fix: str

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Readiness:
    items: tuple[Item, ...]

    @property
    def blocking(self) -> tuple[Item, ...]:
        return tuple(item for item in self.items if item.blocking)

    @property
    def advisory(self) -> tuple[Item, ...]:
        return tuple(item for item in self.items if not item.blocking)

    @property
    def ready(self) -> bool:
        return not self.blocking

    def refusal(self) -> str:
        """Every blocking reason, for a refused Submit, Accept or Issue."""
        return "Not ready: " + " ".join(f"{item.reason}." for item in self.blocking)

    def to_dict(self) -> dict:
        return {"ready": self.ready, "blocking": [item.to_dict() for item in self.blocking],
                "advisory": [item.to_dict() for item in self.advisory]}


def readiness(calibration: Calibration) -> Readiness:
    """The checklist of ``calibration`` as it is now (reads only)."""
    summary = calibration_summary(calibration)
    items = []
    items += _repeated_rtables(calibration, summary)
    items += _parameters(calibration, summary)
    items += _swapped_rows(summary)
    items += _model_check(calibration)
    items += _temperature(calibration)
    items += _evidence(calibration)
    items += _equipment(calibration)
    items += _laboratory()
    items += _advisories(calibration, summary)
    return Readiness(tuple(items))


def _repeated_rtables(calibration, summary) -> list[Item]:
    """Two plates, or two diameters, with the same r-tables (the same file, or the same values): one
    exposure certified as two."""
    tables = []  # (plate label, diameter, sha256, values)
    calibrator = None
    for entry in summary.plates:
        for rtable in active_rtables(entry.plate):
            if calibrator is None:
                calibrator = core_calibrator(calibration.configuration)
            try:
                parsed = core_rtable(rtable, calibrator)
                values = tuple(np.round(np.concatenate([parsed.r_first_mm, parsed.r_second_mm]), 6))
            except ValueError:  # a file the configuration no longer reads: compared by its bytes only
                values = None
            tables.append((entry.plate.label, rtable.diameter, rtable.sha256, values))
    found, seen = [], []
    for label, diameter, sha256, values in tables:
        for other_label, other_diameter, other_sha, other_values in seen:
            if sha256 == other_sha or (values is not None and values == other_values):
                what = "the same file" if sha256 == other_sha else "the same values"
                if label == other_label:
                    found.append(Item("repeated_rtables", True,
                                      f"plate {label}: diameter {diameter} repeats diameter {other_diameter} "
                                      f"({what})", f"upload plate {label}'s own r-table of {diameter}"))
                else:
                    found.append(Item("repeated_rtables", True,
                                      f"plate {label} repeats plate {other_label}'s r-tables ({diameter}, {what})",
                                      f"upload plate {label}'s own r-tables, or delete the plate"))
                break
        seen.append((label, diameter, sha256, values))
    return found


def _parameters(calibration, summary) -> list[Item]:
    """Every plate reduced on the calibration's configuration and with its parameters."""
    found = []
    for entry in summary.plates:
        reduction = entry.reduction
        if reduction is None:
            found.append(Item("unreduced_plate", True, f"plate {entry.plate.label} has no reduction yet",
                              "upload its r-tables"))
            continue
        if reduction.configuration_id != calibration.configuration_id:
            found.append(Item("other_configuration", True,
                              f"plate {entry.plate.label} was reduced on another calibrator configuration",
                              "reduce it again on the calibration's"))
        if (reduction.fit_min_deg != calibration.fit_min_deg
                or reduction.cfl_criterion != calibration.cfl_criterion):
            found.append(Item("other_parameters", True,
                              f"plate {entry.plate.label} was reduced with fit angles from "
                              f"{reduction.fit_min_deg:g}° and the {reduction.cfl_criterion} criterion, the "
                              f"calibration's are {calibration.fit_min_deg:g}° and {calibration.cfl_criterion}",
                              "reduce it again with the calibration's parameters"))
    return found


def _swapped_rows(summary) -> list[Item]:
    """A pair of opposite images whose r changed places (calibration.reduction.plate.swapped_angles): the
    tipping, and every certified figure it feeds, would be wrong."""
    found = []
    for entry in summary.plates:
        for d in (entry.reduction.result["diameters"] if entry.reduction else []):
            if d.get("swapped_beta_deg"):
                first, second = d["banks"]
                angles = ", ".join(f"{b:g}°" for b in d["swapped_beta_deg"])
                found.append(Item("swapped_rows", True, f"plate {entry.plate.label}: the r of {swapped(d)}",
                                  f"check the rows of bank {first} and bank {second} at {angles}, correct the file "
                                  "and upload it again"))
    return found


# The items a reviewer's decision on the evaluation settles (the decision form shows while one stands).
DECISION_ITEMS = ("model_check_failed", "model_check_decided", "readings_named", "readings_named_kept")


def needs_decision(document: dict) -> bool:
    """The evaluation waits for a reviewer: its model check failed, or the blunder test names a reading."""
    return bool(document["model_check"]["failed"] or document.get("outliers"))


def decision_settles(document: dict, decision) -> bool:
    """Whether ``decision`` lets the evaluation go on: a failed check needs "issue with the Birge-scaled
    uncertainty" (which keeps any named reading too); named readings alone, with nothing scaled, "issue with the
    named readings kept"."""
    if decision is None:
        return False
    if document["model_check"]["failed"]:
        return decision.decision == ModelCheckDecision.Decision.ISSUE_SCALED
    return decision.decision == ModelCheckDecision.Decision.ISSUE_KEPT


def _readings(count: int) -> str:
    return f"{count} reading{'s' if count != 1 else ''}"


def _signed(value: float, spec: str) -> str:
    """A number with a true minus sign."""
    return format(value, spec).replace("-", "\u2212")


def _model_check(calibration) -> list[Item]:
    try:
        document, key = certified_figures_and_key(calibration)
    except NotCertifiable as reason:
        return [Item("not_certifiable", True, f"the certified figures cannot be computed: {reason}",
                     "complete or correct the plates")]
    if not needs_decision(document):
        return []
    check = document["model_check"]
    decision = model_check_decision(calibration, key)
    settled = decision_settles(document, decision)
    what = (f"; {decision.decided_by} decided “{decision.get_decision_display()}”" if decision is not None else "")
    items = []
    if check["failed"] and settled:
        items.append(Item("model_check_decided", False,
                          f"the model check failed (σ̂₀ {check['sigma0']:.2f}); {decision.decided_by} decided "
                          f"“{decision.get_decision_display()}”: {decision.cause}", "printed on the certificate"))
    elif check["failed"]:
        items.append(Item("model_check_failed", True,
                          f"the model check failed (σ̂₀ {check['sigma0']:.2f}, p = {check['p_value']:.2g} < 0.01)"
                          f"{what}", "a reviewer records the cause and a decision: refit with another model, "
                          "remeasure, or issue with the Birge-scaled uncertainty"))
    named = named_readings(document)
    if named and settled:
        items.append(Item("readings_named_kept", False,
                          f"the blunder test names {_readings(len(named))}, kept by {decision.decided_by}'s "
                          f"decision: {'; '.join(named)}", "printed on the certificate"))
    elif named:
        items.append(Item("readings_named", True, f"the blunder test names {_readings(len(named))}: "
                          f"{'; '.join(named)}{what}", "check the reading, correct the r-table and upload it again; "
                          "or a reviewer decides to keep it (the certificate then says so)"))
    return items


def _temperature(calibration) -> list[Item]:
    """Away from 20 degC every r is corrected by 1 - alpha (t - 20): alpha (the plate glass less the comparator's
    scale) must be stated, never a silent 0 that removes the correction and its budget line."""
    t = calibration.temperature_c
    if t is None or float(t) == 20.0 or expansion_stated(calibration):
        return []
    return [Item("expansion_unstated", True,
                 f"the plates were measured at {float(t):g} °C but no expansion coefficient (plate glass less the "
                 "comparator's scale) is stated: the correction to 20 °C would be a silent 0",
                 "state it on the calibrator configuration (from the plates' and the comparator's records), or "
                 "set LAB_EXPANSION_PPM_PER_K")]


def _evidence(calibration) -> list[Item]:
    """Every Type B input of the budget rests on evidence (a certificate, a study, a document, with its date):
    outside a demo an input without it blocks; a demo's illustrative values are advisory (and its certificate
    is a SPECIMEN that says so)."""
    missing = [row for row in uncertainty_sources(calibration) if not row["evidence"]]
    if not missing:
        return []
    # each value as the certificate prints it (3 significant digits, a true minus)
    named = ", ".join(f"{row['label']} {minus(format(row['value'], '.3g'))} {row['unit']} ({row['source']})"
                      for row in missing)
    if settings.LAB_DEMO:
        return [Item("inputs_illustrative", False, f"no evidence recorded for {named}: illustrative (demo)",
                     "the certificate prints them as a demo's illustrative values")]
    return [Item("inputs_without_evidence", True, f"no evidence recorded for {named}",
                 "record where each comes from: the configuration's traceability and calibration date, the "
                 "comparator's certificate, the camera's platen evidence, or LAB_UNCERTAINTY_EVIDENCE")]


def _equipment(calibration) -> list[Item]:
    """The calibrator, comparator and thermometer used: calibrated, and not past due on the calibration's date
    (ISO/IEC 17025 6.4, 6.5)."""
    configuration = calibration.configuration
    due, day = configuration.calibration_due, calibration.calibrated_on
    if day is None:  # nothing can be said in calibration on no day: not ready, rather than never overdue
        return [Item("calibration_date_missing", True,
                     "the calibration date is not recorded: the calibrator, comparator and thermometer cannot be "
                     "checked as in calibration on it", "enter Calibrated on, on the calibration's edit page")]
    found = []
    if due is None:  # no date is no proof of being in calibration (#31, 1)
        found.append(Item("calibrator_due_unknown", True,
                          f"the calibrator {configuration.calibrator.serial}'s calibration due date is not "
                          "recorded: it cannot be shown in calibration on this calibration's date",
                          "record it on a new configuration of the calibrator"))
    elif day > due:
        found.append(Item("calibrator_overdue", True,
                          f"the calibrator {configuration.calibrator.serial} was due for calibration on "
                          f"{due:%Y-%m-%d}, before this calibration's date {day:%Y-%m-%d}",
                          "calibrate the calibrator and upload its new configuration"))
    for item, kind in ((calibration.comparator, "comparator"), (calibration.thermometer, "thermometer")):
        if item is None:
            found.append(Item(f"{kind}_unknown", False, f"the {kind} used is not recorded",
                              f"choose it on the calibration's edit page (Equipment lists the lab's {kind}s)"))
            continue
        certificate = certificate_in_force(item, day)
        if certificate is None:
            found.append(Item(f"{kind}_uncalibrated", True,
                              f"the {kind} {item} has no calibration certificate on {day:%Y-%m-%d}",
                              "record its calibration certificate on its equipment page"))
        elif day > certificate.calibration_due:
            found.append(Item(f"{kind}_overdue", True,
                              f"the {kind} {item} was due for calibration on {certificate.calibration_due:%Y-%m-%d} "
                              f"({certificate}), before this calibration's date {day:%Y-%m-%d}",
                              f"calibrate the {kind} and record its new certificate"))
    return found


def _laboratory() -> list[Item]:
    found = []
    if not settings.LAB_NAME.strip() or not settings.LAB_ADDRESS.strip():
        found.append(Item("laboratory_unset", True, "the laboratory's name or address is not set",
                          "set LAB_NAME and LAB_ADDRESS (README, Production)"))
    elif settings.LAB_ADDRESS.strip() == settings.LAB_DEMO_ADDRESS and not settings.LAB_DEMO:
        found.append(Item("laboratory_placeholder", True, "the laboratory's address is the demo's placeholder",
                          "set LAB_ADDRESS (README, Production)"))
    if problem := lab_country_problem():  # a demo states a real one too (config/settings/base.py)
        found.append(Item("laboratory_country", True, problem,
                          "set LAB_COUNTRY to the laboratory's ISO 3166-1 alpha-2 code, e.g. DE (README, "
                          "Configuration)"))
    if not signing_keys.configured():  # the signing key is the laboratory's, checked like its address
        found.append(Item("signing_key_unset", not settings.LAB_DEMO,
                          "no signing key is installed: the certificate would carry no digital signature",
                          "install the laboratory's signing key (README, Signing key)"))
    for problem in signing_keys.problems(timezone.now()):
        found.append(Item("signing_key_unusable", True, f"the signing key cannot sign: {problem}",
                          "install a valid key and certificate (README, Signing key)"))
    if signing_keys.configured():
        found += _timestamps()
    trouble = storage.unavailable()  # the PDF and DCC are stored at issue
    if trouble is not None:
        found.append(Item("storage_unavailable", True, f"the file storage cannot be used: {trouble}",
                          "check STORAGE and its S3_* and AWS_* settings (README, Configuration)"))
    return found


def _timestamps() -> list[Item]:
    """The level of the signature the certificate will get, and what blocks it: outside a demo a timestamp
    from an authority of its own (TSA_URL), unless the laboratory chose PAdES-B-B; for B-LT and B-LTA, CRLs
    that can vouch for the signer now."""
    level = settings.SIGNATURE_LEVEL
    if level not in signing_keys.LEVELS:
        return [Item("signature_level_unknown", True, f"SIGNATURE_LEVEL {level!r} is none of "
                     f"{', '.join(signing_keys.LEVELS)}", "set SIGNATURE_LEVEL (README, Signing key)")]
    source = signing_keys.timestamps()
    if source == "":
        if level == "B-B":
            return [Item("signature_level", False, "the PDF will be signed PAdES-B-B, without a timestamp "
                         "(SIGNATURE_LEVEL = B-B): its signature reads as broken once the signer's certificate "
                         "expires", "name a timestamp authority (TSA_URL) for PAdES-B-LTA")]
        return [Item("timestamp_unset", not settings.LAB_DEMO, "no timestamp authority is named: the PDF's "
                     "signature would carry no timestamp and read as broken once the signer's certificate expires",
                     "set TSA_URL, or SIGNATURE_LEVEL = B-B to sign without one (README, Signing key)")]
    if source == "local" and not settings.LAB_DEMO:
        return [Item("timestamp_local", True, "the timestamps would come from a key of the laboratory's own "
                     "(TSA_KEY_FILE), which proves nothing to anyone else: a demo's", "set TSA_URL")]
    problems = signing_keys.timestamp_problems(timezone.now())
    if problems:
        return [Item("timestamp_unusable", True, f"the timestamp authority cannot timestamp: {problems[0]}",
                     "install a valid TSA certificate, or set TSA_URL")]
    if level in ("B-LT", "B-LTA"):
        problems = signing_keys.revocation_problems(timezone.now())
        if problems:
            return [Item("revocation_unusable", True, f"the revocation data cannot vouch for the signer: "
                         f"{problems[0]}", "install the CA's current CRL (SIGNING_CRL_FILE), or unset it to "
                         "fetch the CRLs and OCSP answers the certificates name")]
    by = settings.TSA_URL if source == "url" else signing_keys.local_authority().subject
    said = {"B-T": "", "B-LT": ", with the revocation data of its certificates",
            "B-LTA": ", with the revocation data of its certificates and a document timestamp over them"}[level]
    return [Item("signature_level", False, f"the PDF will be signed PAdES-{level}, timestamped by {by}{said}",
                 "")]


def _advisories(calibration, summary) -> list[Item]:
    found = []
    plates = [entry.plate for entry in summary.plates]
    without = [plate.label for plate in plates if active_fiducial_file(plate) is None]
    if without:
        found.append(Item("no_fiducials", False, f"no fiducial file for plate{'s' if len(without) > 1 else ''} "
                                                 f"{', '.join(without)}: "
                          + ("the certificate will say “No fiducial file was measured: the PPA and the point of "
                             "symmetry are not placed in a fiducial frame”" if len(without) == len(plates) else
                             "the PPA is placed in the fiducial frame from the other plates' files"),
                          "upload the plate's fiducial file (point,x_mm,y_mm)"))
    missing = [name for name, value in (("filter", calibration.filter_name),
                                        ("resolving power (for the AWAR)", calibration.resolving_power),
                                        ("shutter", calibration.shutter)) if not value]
    if missing:
        found.append(Item("conditions_incomplete", False, f"conditions not given: {', '.join(missing)}",
                          "enter them on the calibration's edit page"))
    if format_size_mm(calibration.camera.format) is None:
        found.append(Item("no_format", False, "the camera has no image format (W x H mm): the certificate will "
                                               "offer no camera-model files",
                          "enter the format on the camera's edit page"))
    orientations = {round(plate.orientation_deg % 360.0, 6) for plate in plates}
    if len(orientations) == 1:
        found.append(Item("one_orientation", False,
                          "every plate has one orientation: the certificate will say “The PoS from the PPA is not "
                          "determined: every plate was exposed at one orientation”",
                          "add a plate with the camera turned 180°"))
    return found
