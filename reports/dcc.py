"""The Digital Calibration Certificate (DCC) of an issued certificate: PTB's XML schema 3.2.0, with its figures in
D-SI 2.1.0, validated offline against the schemas shipped in reports/schemas/ (issue #21, part 1).

The document is built from what the certificate states and nothing live: the snapshot taken at issue (customer,
camera, calibrator, configuration), the certified evaluation the certificate states, and the certificate's own
row (number, revision, what it amends, signatory, dates). Every value is printed as Python's shortest repr of
the float the certificate holds, so a machine reads the figure the PDF rounds, and each uncertainty is the
expanded one with its coverage factor and probability (0.95).
"""

import xml.etree.ElementTree as ET
from functools import lru_cache
from pathlib import Path

from django.conf import settings

from calibration.selectors import calibration_conditions, equipment_used
from common.numbers import expanded
from reports.conformity import CONFORMS, DOES_NOT_CONFORM, calibration_conformity

SCHEMAS = Path(__file__).resolve().parent / "schemas"
DCC = "https://ptb.de/dcc"
SI = "https://ptb.de/si"
XSI = "http://www.w3.org/2001/XMLSchema-instance"
SCHEMA_VERSION = "3.2.0"
SOFTWARE = "Camera calibration laboratory (NBS multicollimator method)"
SOFTWARE_RELEASE = "2026.12"
COVERAGE_PROBABILITY = "0.95"

ET.register_namespace("dcc", DCC)
ET.register_namespace("si", SI)
ET.register_namespace("xsi", XSI)


class DccInvalid(ValueError):
    """The document does not validate against DCC 3.2.0 (a defect here, never the user's)."""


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
# 0.1 um, the tip to 0.1 arc-minute. A certified value and its U are written as the PDF states them.
STATED_PLACES = {r"\milli\metre": 3, r"\micro\metre": 1, r"\arcminute": 1}


def _stated(value: float, unit: str) -> float:
    places = STATED_PLACES.get(unit)
    return value if places is None else round(value, places) + 0.0  # + 0.0: no "-0.0"


def _real(parent, q: dict | None, unit: str, *, value=None, factor=1.0):
    """An si:real with its expanded uncertainty (``q`` a certified quantity, value and U as the PDF states them)
    or without (``value``, as it is)."""
    real = _el(parent, "real", ns=SI)
    _el(real, "value", _number(_stated(q["value"] * factor, unit) if q else value * factor), ns=SI)
    _el(real, "unit", unit, ns=SI)
    if q:
        unc = _el(real, "expandedUnc", ns=SI)
        _el(unc, "uncertainty", _number(_stated(expanded(q) * factor, unit)), ns=SI)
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


def _quantity(parent, name: str, q: dict | None, unit: str, *, ref_type: str, value=None, factor=1.0):
    quantity = _el(parent, "quantity", refType=ref_type)
    _text(quantity, "name", name)
    if q and "coverage_factor" in q:
        _text(quantity, "description", _dof_text(q))
    _real(quantity, q, unit, value=value, factor=factor)
    return quantity


def _list_quantity(parent, name: str, rows, unit: str, *, ref_type: str, factor=1.0):
    """An si:realListXMLList of values with their expanded uncertainties, one per row."""
    quantity = _el(parent, "quantity", refType=ref_type)
    _text(quantity, "name", name)
    if rows and all("coverage_factor" in row["mm"] for row in rows):
        _text(quantity, "description", "In order: " + "; ".join(_dof_text(row["mm"]) for row in rows))
    lst = _el(quantity, "realListXMLList", ns=SI)
    _el(lst, "valueXMLList", " ".join(_number(_stated(row["mm"]["value"] * factor, unit)) for row in rows), ns=SI)
    _el(lst, "unitXMLList", unit, ns=SI)
    unc = _el(lst, "expandedUncXMLList", ns=SI)
    _el(unc, "uncertaintyXMLList", " ".join(_number(_stated(expanded(row["mm"]) * factor, unit)) for row in rows),
        ns=SI)
    _el(unc, "coverageFactorXMLList", " ".join(_number(row["mm"].get("coverage_factor", 2.0)) for row in rows), ns=SI)
    _el(unc, "coverageProbabilityXMLList", " ".join(COVERAGE_PROBABILITY for _ in rows), ns=SI)
    return quantity


def _location(parent, address: str):
    location = _el(parent, "location")
    further = _el(location, "further")
    _el(further, "content", address or "not stated", lang="en")


def _contact(parent, tag: str, name: str, address: str):
    contact = _el(parent, tag)
    _text(contact, "name", name)
    _location(contact, address)
    return contact


def _identification(parent, issuer: str, value: str, name: str):
    identification = _el(parent, "identification")
    _el(identification, "issuer", issuer)
    _el(identification, "value", value)
    _text(identification, "name", name)


def file_name(number: str, revision: int) -> str:
    """The name a revision's DCC is downloaded under (and printed on its PDF's page 1)."""
    return f"{number}-rev{revision}.dcc.xml"


def dcc_document(certificate) -> bytes:
    """The DCC of ``certificate`` (one revision), as UTF-8 XML bytes."""
    calibration, snapshot = certificate.calibration, certificate.snapshot
    result = certificate.certified.result if certificate.certified else None
    if result is None:
        raise DccInvalid(f"certificate {certificate.number} states no calibration adjustment")
    root = ET.Element(f"{{{DCC}}}digitalCalibrationCertificate", {
        "schemaVersion": SCHEMA_VERSION, f"{{{XSI}}}schemaLocation": f"{DCC} https://ptb.de/dcc/v3.2.0/dcc.xsd"})
    admin = _el(root, "administrativeData")
    software = _el(_el(admin, "dccSoftware"), "software")
    _text(software, "name", SOFTWARE)
    _el(software, "release", SOFTWARE_RELEASE)
    _el(software, "type", "application")

    core = _el(admin, "coreData")
    _el(core, "countryCodeISO3166_1", settings.LAB_COUNTRY)
    _el(core, "usedLangCodeISO639_1", "en")
    _el(core, "mandatoryLangCodeISO639_1", "en")
    _el(core, "uniqueIdentifier", f"{certificate.number}-rev{certificate.revision}")
    identifications = _el(core, "identifications")
    _identification(identifications, "calibrationLaboratory", certificate.number, "Certificate number")
    _identification(identifications, "calibrationLaboratory", str(certificate.revision), "Revision")
    if certificate.amends_id:
        amended = certificate.amends
        _identification(identifications, "calibrationLaboratory", f"{amended.number}-rev{amended.revision}",
                        f"Amends (why: {certificate.reason or 'not stated'})")
    if calibration.received_on:
        _el(core, "receiptDate", calibration.received_on.isoformat())
    performed = (calibration.calibrated_on or certificate.issued_at.date()).isoformat()
    _el(core, "beginPerformanceDate", performed)
    _el(core, "endPerformanceDate", performed)
    _el(core, "performanceLocation", "laboratory")
    _el(core, "issueDate", certificate.issued_at.date().isoformat())
    if certificate.amends_id:
        previous = _el(core, "previousReport")
        _text(previous, "referral", "The certificate revision this one amends and supersedes")
        _el(previous, "referralID", f"{certificate.amends.number}-rev{certificate.amends.revision}")
        _el(previous, "procedure", "SHA-256 of the PDF")
        _el(previous, "value", certificate.amends.sha256)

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
    _identification(item_ids, "manufacturer", camera["serial"], "Camera serial number")
    if camera["lens_serial"]:
        _identification(item_ids, "manufacturer", camera["lens_serial"], "Lens serial number")

    laboratory = _el(admin, "calibrationLaboratory")
    _contact(laboratory, "contact", settings.LAB_NAME, settings.LAB_ADDRESS)
    signer = _el(_el(admin, "respPersons"), "respPerson")
    _text(_el(signer, "person"), "name", certificate.signatory.get_full_name() or certificate.signatory.username)
    _el(signer, "role", certificate.signatory_role or "Signatory")
    _el(signer, "mainSigner", "true")
    customer = snapshot["customer"]
    _contact(admin, "customer", customer["name"], customer["address"])

    conditions = calibration_conditions(calibration, result["cfl_mm"]["value"])
    conformity = calibration_conformity(calibration, result, conditions)
    statements = _el(admin, "statements")
    general = _el(statements, "statement")
    _el(general, "norm", "ISO/IEC 17025:2017")
    _el(general, "reference", "7.8.2.1")
    _el(_el(general, "declaration"), "content", "The results relate only to the item calibrated.", lang="en")
    if settings.LAB_DEMO:  # as the PDF is printed SPECIMEN
        specimen = _el(statements, "statement", refType="camera_specimen")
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
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


def _measurement_results(root, result, calibration, snapshot, conditions):
    measurement = _el(_el(root, "measurementResults"), "measurementResult")
    _text(measurement, "name", "Calibration of an aerial mapping camera on a multicollimator calibrator")
    methods = _el(measurement, "usedMethods")
    method = _el(methods, "usedMethod", refType="camera_nbsMulticollimator")
    _text(method, "name", "NBS multicollimator method (F. E. Washer, J. Research NBS, 1956) with one "
                          "least-squares adjustment of all plates")
    _el(_el(method, "description"), "content", f"{result['method']}; CFL criterion {result['cfl_criterion']}; "
        f"Part 1 fit angles from {result['fit_min_deg']:g} degrees", lang="en")
    uncertainty = _el(methods, "usedMethod", refType="basic_uncertainty")
    _text(uncertainty, "name", "Expanded uncertainty")
    _el(_el(uncertainty, "description"), "content", result.get(
        "expanded_uncertainty_basis", "U = k u with k = 2") + "; linear propagation through the adjustment's "
        "covariance (JCGM 100)", lang="en")
    _el(uncertainty, "norm", "JCGM 100:2008")

    equipment = _el(measurement, "measuringEquipments")
    calibrator = _el(equipment, "measuringEquipment", refType="basic_normalUsed")
    _text(calibrator, "name", f"Multicollimator calibrator {snapshot['calibrator']['name']}")
    _el(_el(calibrator, "description"), "content", f"Configuration {snapshot['configuration']['file_name']} "
        f"(SHA-256 {snapshot['configuration']['sha256']}); traceability: "
        f"{snapshot['configuration']['traceability'] or 'not stated'}", lang="en")
    _identification(_el(calibrator, "identifications"), "manufacturer", snapshot["calibrator"]["serial"],
                    "Serial number")
    for used in equipment_used(calibration):
        entry = _el(equipment, "measuringEquipment", refType="basic_normalUsed")
        _text(entry, "name", f"{used['role']} {used['item'].name}")
        record = used["certificate"]
        if record is not None:
            certificate = _el(entry, "certificate")
            _text(certificate, "referral", f"Calibration certificate by {record.issuer}, of "
                                           f"{record.calibrated_on:%Y-%m-%d}, due {record.calibration_due:%Y-%m-%d}")
            _el(certificate, "referralID", record.number)
            _el(certificate, "procedure", "SHA-256 of the certificate file as received")
            _el(certificate, "value", record.sha256 or "not kept")
        _identification(_el(entry, "identifications"), "manufacturer", used["item"].serial, "Serial number")

    influence = _el(measurement, "influenceConditions")
    for label, text in conditions["rows"]:
        condition = _el(influence, "influenceCondition", refType="basic_condition")
        _text(condition, "name", label)
        data = _el(condition, "data")
        if label.lower().startswith("temperature") and calibration.temperature_c is not None:
            _quantity(data, "Temperature", None, r"\degreecelsius", ref_type="basic_temperature",
                      value=float(calibration.temperature_c))
        else:
            _el(_el(data, "text"), "content", text, lang="en")
    if not conditions["rows"]:
        condition = _el(influence, "influenceCondition", refType="basic_condition")
        _text(condition, "name", "Conditions")
        _el(_el(_el(condition, "data"), "text"), "content", "not recorded", lang="en")

    results = _el(measurement, "results")
    _result(results, "cfl", "Calibrated focal length (CFL)", lambda data: _quantity(
        data, "CFL", result["cfl_mm"], r"\milli\metre", ref_type="camera_calibratedFocalLength"))
    _result(results, "principal_distance", "Principal distance", lambda data: _quantity(
        data, "Principal distance", result["principal_distance_mm"], r"\milli\metre",
        ref_type="camera_principalDistance"))
    fiducials = result.get("fiducials") or {}
    for key, name in (("ppa_mm", "Principal point of autocollimation (PPA), from the fiducial centre"),
                      ("point_of_symmetry_mm", "Point of symmetry (PoS), from the fiducial centre")):
        if fiducials.get(key):
            point = fiducials[key]
            _result(results, f"{key}_fc", name, lambda data, point=point, key=key: [
                _quantity(data, f"{axis}, toward mark {'A' if axis == 'x' else 'C'}", point[axis], r"\milli\metre",
                          ref_type=f"camera_{key.removesuffix('_mm')}_{axis}") for axis in "xy"])
    if result.get("point_of_symmetry_mm"):
        point = result["point_of_symmetry_mm"]
        _result(results, "pos_ppa", "Point of symmetry (PoS), from the PPA", lambda data: [
            _quantity(data, axis, point[axis], r"\milli\metre", ref_type=f"camera_pointOfSymmetryFromPPA_{axis}")
            for axis in "xy"])
    _result(results, "tip", "Tip of the calibrator set-up (a diagnostic, not a property of the camera)",
            lambda data: _quantity(data, "epsilon", result["tipping"]["epsilon_deg"], r"\arcminute",
                                   ref_type="camera_tip", factor=60.0))
    rows = result.get("distortion_at_angles") or result["distortion"]
    _result(results, "distortion", "Radial distortion referred to the CFL, the mean of the semi-diagonals",
            lambda data: _distortion(data, rows))
    for entry in result.get("distortion_semi_diagonals", []):
        if entry["azimuth_deg"] is None:
            continue
        _result(results, f"distortion_{entry['azimuth_deg']:g}",
                f"Radial distortion along the semi-diagonal at azimuth {entry['azimuth_deg']:g} degrees",
                lambda data, entry=entry: _distortion(data, entry["distortion"]))
    _result(results, "coefficients", "Coefficients of the radial distortion: dr = K0 r + K1 r^3 + K2 r^5 + K3 r^7 "
            "(r and dr in mm)", lambda data: _coefficients(data, result["coefficients"]))
    check = result["model_check"]
    _result(results, "model_check", "Model check (chi-squared test of the adjustment's residuals)", lambda data: [
        _quantity(data, "sigma0", None, r"\one", ref_type="camera_sigma0", value=check["sigma0"]),
        _quantity(data, "p-value", None, r"\one", ref_type="camera_modelCheckP", value=check["p_value"]),
        _el(_el(data, "text"), "content", "failed at the 1 % level; the adjustment's own share of the uncertainties is "
            "Birge-scaled, the stated external inputs are not" if check["failed"] else "passed", lang="en")])


def _result(results, ident: str, name: str, fill):
    result = _el(results, "result", refType=f"camera_{ident}")
    _text(result, "name", name)
    fill(_el(result, "data"))


def _distortion(data, rows):
    lst = _el(data, "list", refType="camera_distortionTable")
    quantity = _el(lst, "quantity", refType="camera_fieldAngle")
    _text(quantity, "name", "Field angle beta")
    angles = _el(quantity, "realListXMLList", ns=SI)
    _el(angles, "valueXMLList", " ".join(_number(row["beta_deg"]) for row in rows), ns=SI)
    _el(angles, "unitXMLList", r"\degree", ns=SI)
    _list_quantity(lst, "Radial distortion, positive outward", rows, r"\micro\metre", ref_type="camera_distortion",
                   factor=1000.0)


def _coefficients(data, coefficients):
    lst = _el(data, "list", refType="camera_distortionCoefficients")
    names = [name for name in ("K0", "K1", "K2", "K3") if coefficients.get(name)]
    units = {"K0": r"\one", "K1": r"\milli\metre\tothe{-2}", "K2": r"\milli\metre\tothe{-4}",
             "K3": r"\milli\metre\tothe{-6}"}
    for name in names:
        q = coefficients[name]
        if q.get("standard_uncertainty"):
            _quantity(lst, name, q, units[name], ref_type=f"camera_{name}")
    covariance = coefficients.get("covariance")
    if covariance:
        quantity = _el(lst, "quantity", refType="camera_coefficientCovariance")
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


@lru_cache(maxsize=1)
def _schema():
    import xmlschema

    dsig = Path(xmlschema.__file__).resolve().parent / "schemas" / "DSIG" / "xmldsig-core-schema.xsd"
    return xmlschema.XMLSchema(str(SCHEMAS / "dcc_3_2_0.xsd"), allow="local", locations={
        SI: str(SCHEMAS / "dsi_2_1_0.xsd"), "http://www.w3.org/2000/09/xmldsig#": str(dsig)})


def validate(document: bytes) -> None:
    """Raise DccInvalid unless ``document`` validates against DCC 3.2.0 (offline: the shipped schemas)."""
    errors = list(_schema().iter_errors(document.decode("utf-8")))
    if errors:
        raise DccInvalid("; ".join(str(error.reason or error) for error in errors[:5]))
