"""The Digital Calibration Certificate (DCC) of an issued certificate: PTB's XML schema 3.3.0, with its figures in
D-SI 2.2.1, validated offline against the schemas shipped in reports/schemas/ (issue #21, part 1; #33, 2 and 5).
Revisions issued before 3.3.0 are 3.2.0 with D-SI 2.1.0, and are validated and read against those schemas.

The document is built from what the certificate states and nothing live: the snapshot taken at issue (customer,
camera, calibrator, configuration), the certified evaluation the certificate states, and the certificate's own
row (number, revision, its DCC's UUID, what it amends, signatory, dates). Every value is printed as Python's
shortest repr of the float the certificate holds, so a machine reads the figure the PDF rounds, and each
uncertainty is the expanded one with its coverage factor, its probability (0.95) and the effective degrees of
freedom k comes from.

Every refType is declared in ``dcc:refTypeDefinitions``: this laboratory's own (namespace ``camcal``, each one
listed with its unit and meaning in docs/DCC.md, which the site serves at /dcc/reftypes/) and PTB's ``basic``
ones it uses.
"""

import importlib.metadata
import re
import xml.etree.ElementTree as ET
from functools import lru_cache
from pathlib import Path

from django.conf import settings
from django.urls import reverse

from calibration.selectors import calibration_conditions, equipment_used
from common.numbers import expanded
from reports.conformity import CONFORMS, DOES_NOT_CONFORM, calibration_conformity

SCHEMAS = Path(__file__).resolve().parent / "schemas"
DCC = "https://ptb.de/dcc"
SI = "https://ptb.de/si"
XSI = "http://www.w3.org/2001/XMLSchema-instance"
DSIG = "http://www.w3.org/2000/09/xmldsig#"
SCHEMA_VERSION = "3.3.0"
# The schemas of each version written or read here: the DCC's, and the D-SI's it imports (reports/schemas/NOTICE.md).
SCHEMA_FILES = {"3.3.0": ("dcc_3_3_0.xsd", "dsi_2_2_1.xsd"), "3.2.0": ("dcc_3_2_0.xsd", "dsi_2_1_0.xsd")}
SOFTWARE = "Camera calibration laboratory (NBS multicollimator method)"
# PTB's rule for a release: a letter, then one to four numbers of one to three digits ("v1.2.3"); the year of the
# release is its last two digits (2026.12 is v26.12).
SOFTWARE_RELEASE = "v26.12"
COVERAGE_PROBABILITY = "0.95"
# This laboratory's refTypes: their namespace, and the names of the figures the DCC states (docs/DCC.md gives
# each one's unit and meaning; a test checks that the two agree and that every refType written is declared).
NAMESPACE = "camcal"
BASIC = "basic"  # PTB's own refTypes, of which the DCC uses these
BASIC_USED = ("basic_normalUsed", "basic_conformity")
REF_TYPES = (
    "calibratedFocalLength", "principalDistance",
    "ppaFromFiducialCentre", "ppaFromFiducialCentreX", "ppaFromFiducialCentreY",
    "posFromFiducialCentre", "posFromFiducialCentreX", "posFromFiducialCentreY",
    "posFromPpa", "posFromPpaX", "posFromPpaY",
    "setupTip", "setupTipAngle", "setupTipAzimuth",
    "radialDistortionMean", "radialDistortionSemiDiagonal", "semiDiagonalAzimuth", "distortionTable",
    "fieldAngle", "radialDistortion",
    "distortionCoefficients", "coefficientK0", "coefficientK1", "coefficientK2", "coefficientK3",
    "coefficientCovariance",
    "modelCheck", "modelCheckSigma0", "modelCheckPValue", "modelCheckVerdict",
    "effectiveDegreesOfFreedom",
    "multicollimatorMethod", "expandedUncertainty", "condition", "temperature",
    "certificateNumber", "certificateRevision", "amendedRevision", "specimen", "accreditation",
    "calibratorConfiguration", "calibratorTraceability", "equipmentCertificate", "serialNumber",
    "application", "numericalLibrary",
)


def ref(name: str) -> str:
    """The refType of one of this laboratory's names (``REF_TYPES``)."""
    if name not in REF_TYPES:
        raise KeyError(f"{name!r} is not one of the laboratory's refTypes (reports/dcc.py REF_TYPES, docs/DCC.md)")
    return f"{NAMESPACE}_{name}"


ET.register_namespace("dcc", DCC)
ET.register_namespace("si", SI)
ET.register_namespace("xsi", XSI)


class DccInvalid(ValueError):
    """The document does not validate against its DCC schema (a defect here, never the user's)."""


def _el(parent, tag: str, text=None, ns=DCC, **attributes):
    element = ET.SubElement(parent, f"{{{ns}}}{tag}", {k: str(v) for k, v in attributes.items()})
    if text is not None:
        element.text = str(text)
    return element


def _text(parent, tag: str, text: str):
    """A dcc:textType element: one English content."""
    element = _el(parent, tag)
    _el(element, "content", text, lang="en")
    return element


def _number(value: float) -> str:
    return repr(float(value))


# The digits the PDF states (reports/presentation.py): positions and focal lengths to 0.001 mm, distortion to
# 0.1 um, the tip to 0.1 arc-minute and its azimuth to 0.1 degree. A certified value and its U are written as the
# PDF states them.
STATED_PLACES = {r"\milli\metre": 3, r"\micro\metre": 1, r"\arcminute": 1, r"\degree": 1}


def _stated(value: float, unit: str) -> float:
    places = STATED_PLACES.get(unit)
    return value if places is None else round(value, places) + 0.0  # + 0.0: no "-0.0"


def _real(parent, q: dict | None, unit: str, *, value=None, factor=1.0, stated=True):
    """An si:real with its expanded uncertainty (``q`` a certified quantity, value and U as the PDF states them)
    or without (``value``, as it is)."""
    def as_stated(number):
        return _stated(number, unit) if stated else number

    real = _el(parent, "real", ns=SI)
    _el(real, "value", _number(as_stated(q["value"] * factor) if q else value * factor), ns=SI)
    _el(real, "unit", unit, ns=SI)
    if q:
        unc = _el(real, "expandedUnc", ns=SI)
        _el(unc, "uncertainty", _number(as_stated(expanded(q) * factor)), ns=SI)
        _el(unc, "coverageFactor", _number(q.get("coverage_factor", 2.0)), ns=SI)
        _el(unc, "coverageProbability", COVERAGE_PROBABILITY, ns=SI)
    return real


def _dof_text(q: dict) -> str:
    """The basis of a quantity's k: its effective degrees of freedom (Welch-Satterthwaite)."""
    dof = q.get("effective_dof")
    k = q.get("coverage_factor", 2.0)
    if dof is None:
        return f"infinite effective degrees of freedom: k = {k:.2f} (normal, 95 %)"
    return f"effective degrees of freedom {dof:.1f} (Welch-Satterthwaite): k = {k:.2f} (Student's t, 95 %)"


def _dof(parent, quantities: list[dict]) -> None:
    r"""Beside k, machine-readable: the effective degrees of freedom k comes from, one per value (in order), as a
    number (\one), or as the words "infinite" where they are (k from the normal distribution)."""
    meta = _el(_el(parent, "measurementMetaData"), "metaData", refType=ref("effectiveDegreesOfFreedom"))
    _text(meta, "name", "Effective degrees of freedom of k (Welch-Satterthwaite)")
    _el(_el(meta, "declaration"), "content", "; ".join(_dof_text(q) for q in quantities), lang="en")
    finite = [q.get("effective_dof") for q in quantities]
    if all(dof is not None for dof in finite):
        quantity = _el(_el(meta, "data"), "quantity", refType=ref("effectiveDegreesOfFreedom"))
        if len(finite) == 1:
            _real(quantity, None, r"\one", value=finite[0], stated=False)
        else:
            lst = _el(quantity, "realListXMLList", ns=SI)
            _el(lst, "valueXMLList", " ".join(_number(dof) for dof in finite), ns=SI)
            _el(lst, "unitXMLList", r"\one", ns=SI)


def _quantity(parent, name: str, q: dict | None, unit: str, *, ref_type: str, value=None, factor=1.0, stated=True):
    quantity = _el(parent, "quantity", refType=ref_type)
    _text(quantity, "name", name)
    if q and "coverage_factor" in q:
        _text(quantity, "description", _dof_text(q))
    _real(quantity, q, unit, value=value, factor=factor, stated=stated)
    if q and "coverage_factor" in q:
        _dof(quantity, [q])
    return quantity


def _list_quantity(parent, name: str, rows, unit: str, *, ref_type: str, factor=1.0):
    """An si:realListXMLList of values with their expanded uncertainties, one per row."""
    quantity = _el(parent, "quantity", refType=ref_type)
    _text(quantity, "name", name)
    with_k = rows and all("coverage_factor" in row["mm"] for row in rows)
    if with_k:
        _text(quantity, "description", "In order: " + "; ".join(_dof_text(row["mm"]) for row in rows))
    lst = _el(quantity, "realListXMLList", ns=SI)
    _el(lst, "valueXMLList", " ".join(_number(_stated(row["mm"]["value"] * factor, unit)) for row in rows), ns=SI)
    _el(lst, "unitXMLList", unit, ns=SI)
    unc = _el(lst, "expandedUncXMLList", ns=SI)
    _el(unc, "uncertaintyXMLList", " ".join(_number(_stated(expanded(row["mm"]) * factor, unit)) for row in rows),
        ns=SI)
    _el(unc, "coverageFactorXMLList", " ".join(_number(row["mm"].get("coverage_factor", 2.0)) for row in rows), ns=SI)
    _el(unc, "coverageProbabilityXMLList", " ".join(COVERAGE_PROBABILITY for _ in rows), ns=SI)
    if with_k:
        _dof(quantity, [row["mm"] for row in rows])
    return quantity


def _location(parent, address: str, *, street="", post_code="", city="", country=""):
    """A dcc:location: the parts of the address that are known (street, post code, city, ISO 3166-1 country),
    and the address as written, always."""
    location = _el(parent, "location")
    for tag, part in (("street", street), ("postCode", post_code), ("city", city), ("countryCode", country)):
        if part and part.strip():
            _el(location, tag, part.strip())
    further = _el(location, "further")
    _el(further, "content", address or "not stated", lang="en")


def _contact(parent, tag: str, name: str, address: str, **parts):
    contact = _el(parent, tag)
    _text(contact, "name", name)
    _location(contact, address, **parts)
    return contact


def _identification(parent, issuer: str, value: str, name: str, ref_type: str | None = None):
    identification = _el(parent, "identification", **({"refType": ref_type} if ref_type else {}))
    _el(identification, "issuer", issuer)
    _el(identification, "value", value)
    _text(identification, "name", name)


def _release(version: str) -> str:
    """A release in PTB's format ("v" and up to four numbers of one to three digits) from a package's version."""
    numbers = re.match(r"\d+(?:\.\d+)*", version)
    parts = [part for part in (numbers.group(0).split(".") if numbers else []) if len(part) <= 3][:4]
    return "v" + ".".join(parts or ["0"])


def _software(parent, name: str, release: str, kind: str, description: str, ref_type: str):
    software = _el(parent, "software", refType=ref_type)
    _text(software, "name", name)
    _el(software, "release", release)
    _el(software, "type", kind)
    _el(_el(software, "description"), "content", description, lang="en")


def file_name(number: str, revision: int) -> str:
    """The name a revision's DCC is downloaded under (and printed on its PDF's page 1)."""
    return f"{number}-rev{revision}.dcc.xml"


def unique_identifier(certificate) -> str:
    """The DCC's ``uniqueIdentifier``: the revision's UUID (urn:uuid:..., RFC 9562), globally unique, kept with
    the revision. (Revisions issued before it was kept stated "CAL-YYYY-NNNN-revN"; their files stay as issued.)"""
    return certificate.dcc_uuid.urn


def dcc_document(certificate) -> bytes:
    """The DCC of ``certificate`` (one revision), as UTF-8 XML bytes."""
    calibration, snapshot = certificate.calibration, certificate.snapshot
    result = certificate.certified.result if certificate.certified else None
    if result is None:
        raise DccInvalid(f"certificate {certificate.number} states no calibration adjustment")
    root = ET.Element(f"{{{DCC}}}digitalCalibrationCertificate", {
        "schemaVersion": SCHEMA_VERSION,
        f"{{{XSI}}}schemaLocation": f"{DCC} https://ptb.de/dcc/v{SCHEMA_VERSION}/dcc.xsd"})
    admin = _el(root, "administrativeData")
    _software(_el(admin, "dccSoftware"), SOFTWARE, SOFTWARE_RELEASE, "application",
              "Made this DCC from the issued certificate", ref("application"))
    definitions = _el(admin, "refTypeDefinitions")  # filled at the end, with every refType the document uses

    core = _el(admin, "coreData")
    _el(core, "countryCodeISO3166_1", settings.LAB_COUNTRY)
    _el(core, "usedLangCodeISO639_1", "en")
    _el(core, "mandatoryLangCodeISO639_1", "en")
    _el(core, "uniqueIdentifier", unique_identifier(certificate))
    identifications = _el(core, "identifications")
    _identification(identifications, "calibrationLaboratory", certificate.number, "Certificate number",
                    ref("certificateNumber"))
    _identification(identifications, "calibrationLaboratory", str(certificate.revision), "Revision",
                    ref("certificateRevision"))
    amended = certificate.amends if certificate.amends_id else None
    if amended is not None:
        _identification(identifications, "calibrationLaboratory", f"{amended.number}-rev{amended.revision}",
                        f"Amends (why: {certificate.reason or 'not stated'})", ref("amendedRevision"))
    if calibration.received_on:
        _el(core, "receiptDate", calibration.received_on.isoformat())
    performed = (calibration.calibrated_on or certificate.issued_at.date()).isoformat()
    _el(core, "beginPerformanceDate", performed)
    _el(core, "endPerformanceDate", performed)
    _el(core, "performanceLocation", "laboratory")
    _el(core, "issueDate", certificate.issued_at.date().isoformat())
    if amended is not None:
        replaced = issued_identifier(amended)
        if replaced:  # the amended revision's own DCC, as a machine read it
            change = _el(core, "reportAmendedSubstituted")
            _el(change, "typeOfChange", "amended")
            _el(change, "replacedUniqueIdentifier", replaced)
        previous = _el(core, "previousReport")
        _text(previous, "referral", "The certificate revision this one amends and supersedes")
        _el(previous, "referralID", f"{amended.number}-rev{amended.revision}")
        _el(previous, "procedure", "SHA-256 of the PDF")
        _el(previous, "value", amended.sha256)

    camera = snapshot["camera"]
    item = _el(_el(admin, "items"), "item")
    _text(item, "name", "Aerial mapping camera")
    _el(_el(item, "description"), "content", f"Lens {camera['lens_make']} {camera['lens_model']}".strip()
        + (f", serial {camera['lens_serial']}" if camera["lens_serial"] else "")
        + (f"; nominal focal length {camera['nominal_focal_length_mm']} mm" if camera["nominal_focal_length_mm"]
           else "") + (f"; format {camera['format']}" if camera["format"] else ""), lang="en")
    manufacturer = _el(item, "manufacturer")
    _text(manufacturer, "name", camera["make"] or "not stated")
    _el(item, "model", camera["model"] or "not stated")
    item_ids = _el(item, "identifications")
    _identification(item_ids, "manufacturer", camera["serial"], "Camera serial number", ref("serialNumber"))
    if camera["lens_serial"]:
        _identification(item_ids, "manufacturer", camera["lens_serial"], "Lens serial number", ref("serialNumber"))

    laboratory = _el(admin, "calibrationLaboratory")
    if settings.LAB_ACCREDITATION_NUMBER.strip():
        _el(laboratory, "calibrationLaboratoryCode", settings.LAB_ACCREDITATION_NUMBER.strip())
    _contact(laboratory, "contact", settings.LAB_NAME, settings.LAB_ADDRESS, street=settings.LAB_STREET,
             post_code=settings.LAB_POST_CODE, city=settings.LAB_CITY, country=settings.LAB_COUNTRY)
    signer = _el(_el(admin, "respPersons"), "respPerson")
    _text(_el(signer, "person"), "name", certificate.signatory.get_full_name() or certificate.signatory.username)
    _el(signer, "role", certificate.signatory_role or "Signatory")
    _el(signer, "mainSigner", "true")
    customer = snapshot["customer"]
    _contact(admin, "customer", customer["name"], customer["address"], street=customer.get("street", ""),
             post_code=customer.get("post_code", ""), city=customer.get("city", ""),
             country=customer.get("country", ""))

    conditions = calibration_conditions(calibration, result["cfl_mm"]["value"])
    conformity = calibration_conformity(calibration, result, conditions)
    statements = _el(admin, "statements")
    general = _el(statements, "statement")
    _el(general, "norm", "ISO/IEC 17025:2017")
    _el(general, "reference", "7.8.2.1")
    _el(_el(general, "declaration"), "content", "The results relate only to the item calibrated.", lang="en")
    if settings.LAB_ACCREDITATION_NUMBER.strip():
        _accreditation(statements)
    if settings.LAB_DEMO:  # as the PDF is printed SPECIMEN: said for a machine too, by its refType
        specimen = _el(statements, "statement", refType=ref("specimen"))
        _text(specimen, "name", "SPECIMEN")
        _el(_el(specimen, "declaration"), "content", "SPECIMEN: issued by a demonstration laboratory; its address "
            "and the plates' fiducial files are illustrative. This document certifies nothing.", lang="en")
    if conformity:
        for s in conformity["statements"]:
            statement = _el(statements, "statement", refType="basic_conformity")
            _el(_el(statement, "declaration"), "content", f"{s.figure}: {s.verdict} (limit {s.limit}; "
                f"{conformity['rule']}, agreed with {conformity['specification'].agreed_with}). "
                f"{conformity['risk_basis']}", lang="en")
            if s.verdict in (CONFORMS, DOES_NOT_CONFORM):
                _el(statement, "conformity", "pass" if s.verdict == CONFORMS else "fail")

    _measurement_results(root, result, calibration, snapshot, conditions)
    _ref_type_definitions(definitions, root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


def issued_identifier(certificate) -> str:
    """The ``uniqueIdentifier`` the revision's DCC states as issued ('' for one issued before DCCs were kept):
    its UUID since #33, "CAL-YYYY-NNNN-revN" before."""
    document = certificate.dcc
    if document is None:
        return ""
    found = ET.fromstring(document).find(f"{{{DCC}}}administrativeData/{{{DCC}}}coreData/{{{DCC}}}uniqueIdentifier")
    return (found.text or "").strip() if found is not None else ""


def _accreditation(statements):
    """The laboratory's accreditation (ISO/IEC 17025 by its body, under its number), where it has one."""
    body, number = settings.LAB_ACCREDITATION_BODY.strip(), settings.LAB_ACCREDITATION_NUMBER.strip()
    statement = _el(statements, "statement", refType=ref("accreditation"))
    _text(statement, "name", "Accreditation")
    _el(statement, "norm", "ISO/IEC 17025:2017")
    _el(statement, "reference", number)
    _el(_el(statement, "declaration"), "content", f"The laboratory is accredited to ISO/IEC 17025 by "
        f"{body or 'its accreditation body'} under accreditation number {number}.", lang="en")
    if body:
        authority = _el(statement, "respAuthority")
        _text(authority, "name", body)
        _location(authority, "")


def _ref_type_definitions(definitions, root):
    """Declare every refType the document uses: this laboratory's namespace with a link to its documentation
    (docs/DCC.md, served by the laboratory's site) and PTB's basic ones."""
    used = sorted({token for element in root.iter() for token in element.get("refType", "").split()})
    unknown = [name for name in used if name.split("_", 1)[0] not in (NAMESPACE, BASIC)
               or (name.startswith(f"{NAMESPACE}_") and name.split("_", 1)[1] not in REF_TYPES)
               or (name.startswith(f"{BASIC}_") and name not in BASIC_USED)]
    if unknown:
        raise DccInvalid(f"refTypes used but not declared: {', '.join(unknown)}")
    ours = [name for name in used if name.startswith(f"{NAMESPACE}_")]
    mine = _el(definitions, "refTypeDefinition")
    _text(mine, "name", f"refTypes of {settings.LAB_NAME} for camera calibration")
    _el(_el(mine, "description"), "content", "Used here: " + " ".join(ours) + ". Each one's quantity, unit and "
        "meaning are listed at the link.", lang="en")
    _el(mine, "namespace", NAMESPACE)
    _el(mine, "link", settings.SITE_URL.rstrip("/") + reverse("reports:dcc-reftypes"))
    _el(mine, "release", SOFTWARE_RELEASE)
    basic = [name for name in used if name.startswith(f"{BASIC}_")]
    if basic:
        ptb = _el(definitions, "refTypeDefinition")
        _text(ptb, "name", "PTB's basic refTypes")
        _el(_el(ptb, "description"), "content", "Used here: " + " ".join(basic) + ".", lang="en")
        _el(ptb, "namespace", BASIC)
        _el(ptb, "link", "https://dccwiki.ptb.de/en/home")


def _measurement_results(root, result, calibration, snapshot, conditions):
    measurement = _el(_el(root, "measurementResults"), "measurementResult")
    _text(measurement, "name", "Calibration of an aerial mapping camera on a multicollimator calibrator")
    methods = _el(measurement, "usedMethods")
    method = _el(methods, "usedMethod", refType=ref("multicollimatorMethod"))
    _text(method, "name", "NBS multicollimator method (F. E. Washer, J. Research NBS, 1956) with one "
                          "least-squares adjustment of all plates")
    _el(_el(method, "description"), "content", f"{result['method']}; CFL criterion {result['cfl_criterion']}; "
        f"Part 1 fit angles from {result['fit_min_deg']:g} degrees", lang="en")
    uncertainty = _el(methods, "usedMethod", refType=ref("expandedUncertainty"))
    _text(uncertainty, "name", "Expanded uncertainty")
    _el(_el(uncertainty, "description"), "content", result.get(
        "expanded_uncertainty_basis", "U = k u with k = 2") + "; linear propagation through the adjustment's "
        "covariance (JCGM 100)", lang="en")
    _el(uncertainty, "norm", "JCGM 100:2008")
    used = _el(measurement, "usedSoftware")
    _software(used, SOFTWARE, SOFTWARE_RELEASE, "application", "Reduced each plate (Washer 1956) and adjusted all "
              "plates of the calibration (docs/METHOD.md), giving every figure stated here", ref("application"))
    for package in ("numpy", "scipy"):
        _software(used, package, _release(importlib.metadata.version(package)), "library",
                  "The numerical core's library, at the release installed where the certificate was issued",
                  ref("numericalLibrary"))

    equipment = _el(measurement, "measuringEquipments")
    _calibrator(equipment, snapshot)
    day = calibration.calibrated_on
    for used_item in equipment_used(calibration):
        entry = _el(equipment, "measuringEquipment", refType="basic_normalUsed")
        _text(entry, "name", f"{used_item['role']} {used_item['item'].name}")
        record = used_item["certificate"]
        if record is not None:
            certificate = _el(entry, "certificate", refType=ref("equipmentCertificate"))
            _text(certificate, "referral", f"Calibration certificate by {record.issuer}, of "
                                           f"{record.calibrated_on:%Y-%m-%d}, due {record.calibration_due:%Y-%m-%d}")
            _el(certificate, "referralID", record.number)
            _el(certificate, "procedure", "SHA-256 of the certificate file as received")
            _el(certificate, "value", record.sha256 or "not kept")
            if day is not None:  # its certificate in force on the calibration's day, within its validity or not
                _el(certificate, "inValidityRange", str(record.calibrated_on <= day <= record.calibration_due)
                    .lower())
        ids = _el(entry, "identifications")
        _identification(ids, "manufacturer", used_item["item"].serial, "Serial number", ref("serialNumber"))
        if record is not None:
            _identification(ids, "other", record.number, f"Calibration certificate number, issued by {record.issuer}",
                            ref("equipmentCertificate"))

    influence = _el(measurement, "influenceConditions")
    for label, text in conditions["rows"]:
        condition = _el(influence, "influenceCondition", refType=ref("condition"))
        _text(condition, "name", label)
        data = _el(condition, "data")
        if label.lower().startswith("temperature") and calibration.temperature_c is not None:
            _quantity(data, "Temperature", None, r"\degreecelsius", ref_type=ref("temperature"),
                      value=float(calibration.temperature_c))
        else:
            _el(_el(data, "text"), "content", text, lang="en")
    if not conditions["rows"]:
        condition = _el(influence, "influenceCondition", refType=ref("condition"))
        _text(condition, "name", "Conditions")
        _el(_el(_el(condition, "data"), "text"), "content", "not recorded", lang="en")

    _results(_el(measurement, "results"), result)


def _calibrator(equipment, snapshot):
    """The multicollimator calibrator: its configuration file (by its SHA-256) and what makes it traceable, the
    calibration certificate of its collimator angles (issuer, number, dates and SHA-256, where the configuration
    records them; else the reference it was uploaded with), as identifications a machine reads."""
    configuration = snapshot["configuration"]
    calibrator = _el(equipment, "measuringEquipment", refType="basic_normalUsed")
    _text(calibrator, "name", f"Multicollimator calibrator {snapshot['calibrator']['name']}")
    _el(_el(calibrator, "description"), "content", f"Configuration {configuration['file_name']} "
        f"(SHA-256 {configuration['sha256']}); traceability: {configuration['traceability'] or 'not stated'}",
        lang="en")
    if configuration.get("certificate_number"):
        certificate = _el(calibrator, "certificate", refType=ref("calibratorTraceability"))
        _text(certificate, "referral", f"Calibration certificate of the collimator angles by "
              f"{configuration.get('certificate_issuer') or 'not stated'}"
              + (f", of {configuration['calibrated_on']}" if configuration.get("calibrated_on") else "")
              + (f", due {configuration['calibration_due']}" if configuration.get("calibration_due") else ""))
        _el(certificate, "referralID", configuration["certificate_number"])
        _el(certificate, "procedure", "SHA-256 of the certificate file as received")
        _el(certificate, "value", configuration.get("certificate_sha256") or "not kept")
    ids = _el(calibrator, "identifications")
    _identification(ids, "manufacturer", snapshot["calibrator"]["serial"], "Serial number", ref("serialNumber"))
    _identification(ids, "calibrationLaboratory", configuration["sha256"],
                    f"SHA-256 of the configuration file {configuration['file_name']} (the collimator angles used)",
                    ref("calibratorConfiguration"))
    if configuration.get("certificate_number"):
        _identification(ids, "other", configuration["certificate_number"], "Calibration certificate number of the "
                        f"collimator angles, issued by {configuration.get('certificate_issuer') or 'not stated'}",
                        ref("calibratorTraceability"))
    elif configuration["traceability"]:
        _identification(ids, "other", configuration["traceability"], "Reference of the calibration of the "
                        "collimator angles (as recorded with the configuration)", ref("calibratorTraceability"))


def _results(results, result):
    _result(results, "Calibrated focal length (CFL)", None, lambda data: _quantity(
        data, "CFL", result["cfl_mm"], r"\milli\metre", ref_type=ref("calibratedFocalLength")))
    _result(results, "Principal distance", None, lambda data: _quantity(
        data, "Principal distance", result["principal_distance_mm"], r"\milli\metre",
        ref_type=ref("principalDistance")))
    fiducials = result.get("fiducials") or {}
    for key, name, group in (
            ("ppa_mm", "Principal point of autocollimation (PPA), from the fiducial centre", "ppaFromFiducialCentre"),
            ("point_of_symmetry_mm", "Point of symmetry (PoS), from the fiducial centre", "posFromFiducialCentre")):
        if fiducials.get(key):
            point = fiducials[key]
            _result(results, name, ref(group), lambda data, point=point, group=group: [
                _quantity(data, f"{axis}, toward mark {'A' if axis == 'x' else 'C'}", point[axis], r"\milli\metre",
                          ref_type=ref(f"{group}{axis.upper()}")) for axis in "xy"])
    if result.get("point_of_symmetry_mm"):
        point = result["point_of_symmetry_mm"]
        _result(results, "Point of symmetry (PoS), from the PPA", ref("posFromPpa"), lambda data: [
            _quantity(data, axis, point[axis], r"\milli\metre", ref_type=ref(f"posFromPpa{axis.upper()}"))
            for axis in "xy"])
    _result(results, "Tip of the calibrator set-up (a diagnostic, not a property of the camera)", ref("setupTip"),
            lambda data: _tip(data, result["tipping"]))
    rows = result.get("distortion_at_angles") or result["distortion"]
    _result(results, "Radial distortion referred to the CFL, the mean of the semi-diagonals",
            ref("radialDistortionMean"), lambda data: _distortion(data, rows))
    for entry in result.get("distortion_semi_diagonals", []):
        if entry["azimuth_deg"] is None:
            continue
        _result(results, f"Radial distortion along the semi-diagonal at azimuth {entry['azimuth_deg']:g} degrees",
                ref("radialDistortionSemiDiagonal"), lambda data, entry=entry: [
                    _quantity(data, "Azimuth of the semi-diagonal (calibrator's frame)", None, r"\degree",
                              ref_type=ref("semiDiagonalAzimuth"), value=entry["azimuth_deg"], stated=False),
                    _distortion(data, entry["distortion"])])
    _result(results, "Coefficients of the radial distortion: dr = K0 r + K1 r^3 + K2 r^5 + K3 r^7 (r and dr in mm)",
            ref("distortionCoefficients"), lambda data: _coefficients(data, result["coefficients"]))
    check = result["model_check"]
    _result(results, "Model check (chi-squared test of the adjustment's residuals)", ref("modelCheck"), lambda data: [
        _quantity(data, "sigma0", None, r"\one", ref_type=ref("modelCheckSigma0"), value=check["sigma0"]),
        _quantity(data, "p-value", None, r"\one", ref_type=ref("modelCheckPValue"), value=check["p_value"]),
        _el(_el(data, "text", refType=ref("modelCheckVerdict")), "content", "failed at the 1 % level; the "
            "adjustment's own share of the uncertainties is Birge-scaled, the stated external inputs are not"
            if check["failed"] else "passed", lang="en")])


def _result(results, name: str, ref_type: str | None, fill):
    """One result: a group of quantities carries its refType; a result of one quantity is named by its quantity's."""
    result = _el(results, "result", **({"refType": ref_type} if ref_type else {}))
    _text(result, "name", name)
    fill(_el(result, "data"))


def _tip(data, tipping):
    """The tip of the set-up (epsilon) and, as a quantity of its own, its azimuth (calibrator's frame)."""
    _quantity(data, "epsilon", tipping["epsilon_deg"], r"\arcminute", ref_type=ref("setupTipAngle"), factor=60.0)
    azimuth = tipping.get("azimuth")
    if azimuth:
        _quantity(data, "Azimuth of the tip (calibrator's frame)", azimuth, r"\degree", ref_type=ref("setupTipAzimuth"))
    elif tipping.get("azimuth_deg") is not None:
        _quantity(data, "Azimuth of the tip (calibrator's frame)", None, r"\degree", ref_type=ref("setupTipAzimuth"),
                  value=tipping["azimuth_deg"])


def _distortion(data, rows):
    lst = _el(data, "list", refType=ref("distortionTable"))
    quantity = _el(lst, "quantity", refType=ref("fieldAngle"))
    _text(quantity, "name", "Field angle beta")
    angles = _el(quantity, "realListXMLList", ns=SI)
    _el(angles, "valueXMLList", " ".join(_number(row["beta_deg"]) for row in rows), ns=SI)
    _el(angles, "unitXMLList", r"\degree", ns=SI)
    _list_quantity(lst, "Radial distortion, positive outward", rows, r"\micro\metre", ref_type=ref("radialDistortion"),
                   factor=1000.0)
    return lst


def _coefficients(data, coefficients):
    lst = _el(data, "list", refType=ref("distortionCoefficients"))
    names = [name for name in ("K0", "K1", "K2", "K3") if coefficients.get(name)]
    units = {"K0": r"\one", "K1": r"\milli\metre\tothe{-2}", "K2": r"\milli\metre\tothe{-4}",
             "K3": r"\milli\metre\tothe{-6}"}
    for name in names:
        q = coefficients[name]
        if q.get("standard_uncertainty"):
            _quantity(lst, name, q, units[name], ref_type=ref(f"coefficient{name}"))
    covariance = coefficients.get("covariance")
    if covariance:
        quantity = _el(lst, "quantity", refType=ref("coefficientCovariance"))
        _text(quantity, "name", f"Covariance of {', '.join(names)} (row by row, each entry in the product of its "
                                "row's and column's units)")
        size = len(names)
        matrix = _el(quantity, "realListXMLList", ns=SI)
        _el(matrix, "valueXMLList", " ".join(_number(v) for row in covariance[:size] for v in row[:size]), ns=SI)
        _el(matrix, "unitXMLList", " ".join(_product_unit(i, j) for i in range(size) for j in range(size)), ns=SI)


def _product_unit(i: int, j: int) -> str:
    """The unit of K_i K_j (K_i in mm^-2i): mm^-2(i + j), or \\one."""
    power = 2 * (i + j)
    return r"\one" if power == 0 else rf"\milli\metre\tothe{{-{power}}}"


def schema_version(document: bytes) -> str:
    """The schemaVersion a DCC states ('' when it is no DCC)."""
    match = re.search(rb"<(?:\w+:)?digitalCalibrationCertificate\b[^>]*?\bschemaVersion=\"([0-9.]+)\"", document)
    return match.group(1).decode() if match else ""


@lru_cache(maxsize=2)
def _schema(version: str = SCHEMA_VERSION):
    """The DCC schema of ``version`` with the D-SI and XML-DSig schemas it imports, all from reports/schemas/."""
    import xmlschema

    dcc_file, dsi_file = SCHEMA_FILES[version]
    return xmlschema.XMLSchema(str(SCHEMAS / dcc_file), allow="local", locations={
        SI: str(SCHEMAS / dsi_file), DSIG: str(SCHEMAS / "xmldsig-core-schema.xsd")})


def validate(document: bytes) -> None:
    """Raise DccInvalid unless ``document`` validates against the DCC schema of the version it states (3.3.0, or
    3.2.0 for revisions issued before it), offline: the shipped schemas."""
    version = schema_version(document)
    if version not in SCHEMA_FILES:
        raise DccInvalid(f"schemaVersion {version or 'missing'}: not one of {', '.join(SCHEMA_FILES)}")
    errors = list(_schema(version).iter_errors(document.decode("utf-8")))
    if errors:
        raise DccInvalid("; ".join(str(error.reason or error) for error in errors[:5]))
