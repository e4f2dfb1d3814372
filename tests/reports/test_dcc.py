"""The Digital Calibration Certificate (issue #21, part 1; #33, 2 and 5): PTB's DCC 3.3.0 with D-SI 2.2.1, validated
offline by xmlschema and lxml (validators we did not write) against the schemas shipped in reports/schemas/, and
checked by PTB's own rule checker (dcclib), offline."""

import importlib.metadata
import re
import socket
import urllib.request
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import xmlschema
from django.urls import reverse
from rest_framework.test import APIClient

from reports import dcc

# One issued certificate for the module: its tests read its DCC.
pytestmark = pytest.mark.usefixtures("certificate_world")

NS = {"dcc": dcc.DCC, "si": dcc.SI}


def cfl_of(document: bytes) -> tuple[float, float, float]:
    root = ET.fromstring(document)
    real = root.find(".//dcc:result/dcc:data/dcc:quantity[@refType='camcal_calibratedFocalLength']/si:real", NS)
    return (float(real.find("si:value", NS).text), float(real.find("si:expandedUnc/si:uncertainty", NS).text),
            float(real.find("si:expandedUnc/si:coverageFactor", NS).text))


def test_an_issued_certificates_dcc_validates_and_states_the_certified_cfl(issued, settings):
    document = dcc.dcc_document(issued)
    dcc.validate(document)
    schema = dcc._schema()
    assert schema.is_valid(document.decode()) and schema.version == "3.3.0" == dcc.schema_version(document)
    cfl = issued.certified.result["cfl_mm"]
    value, expanded, k = cfl_of(document)
    # as the PDF states them: to 0.001 mm (#30, 8)
    assert value == round(cfl["value"], 3) and expanded == round(cfl["expanded_uncertainty"], 3)
    assert k == pytest.approx(cfl["coverage_factor"])
    root = ET.fromstring(document)
    assert root.find(".//dcc:uniqueIdentifier", NS).text == f"urn:uuid:{issued.dcc_uuid}"
    assert root.find(".//dcc:respPerson/dcc:mainSigner", NS).text == "true"
    serial = root.find(".//dcc:item/dcc:identifications/dcc:identification/dcc:value", NS).text
    assert serial == issued.snapshot["camera"]["serial"]
    specimen = root.find(".//dcc:statement[@refType='camcal_specimen']", NS)
    assert (specimen is not None) == settings.LAB_DEMO  # a demo lab's DCC says what its PDF prints
    assert specimen.find("dcc:name/dcc:content", NS).text == "SPECIMEN"
    settings.LAB_DEMO = not settings.LAB_DEMO
    flipped = ET.fromstring(dcc.dcc_document(issued)).find(".//dcc:statement[@refType='camcal_specimen']", NS)
    assert (flipped is not None) == settings.LAB_DEMO


def test_a_broken_dcc_fails_the_schema(issued):
    document = dcc.dcc_document(issued).replace(b"<dcc:performanceLocation>laboratory", b"<dcc:performanceLocation>")
    with pytest.raises(dcc.DccInvalid):
        dcc.validate(document)
    value = dcc.dcc_document(issued).replace(b"<si:unit>\\milli\\metre</si:unit>", b"", 1)
    with pytest.raises(xmlschema.XMLSchemaValidationError):
        dcc._schema().validate(value.decode())


def test_the_api_answers_the_dcc_to_staff_and_to_its_customer_only(issued, customer_user, people, db):
    from reports.models import CustomerMembership
    from tests.factories import CUSTOMER, make_user

    url = reverse("api-certificate-dcc", args=[issued.number])
    api = APIClient()
    api.force_authenticate(people["reviewer"])
    response = api.get(url)
    assert response.status_code == 200 and response["Content-Type"].startswith("application/xml")
    dcc.validate(response.content)
    api.force_authenticate(customer_user)
    assert api.get(url).status_code == 200
    from calibration.models import Customer

    stranger = make_user("stranger", CUSTOMER)
    CustomerMembership.objects.create(user=stranger, customer=Customer.objects.create(name="Another"))
    api.force_authenticate(stranger)
    assert api.get(url).status_code == 404
    api.force_authenticate(None)
    assert api.get(url).status_code == 401


def test_the_dcc_states_each_ks_degrees_of_freedom_and_the_covariance_in_its_own_units(issued):
    """#30, 8: beside each k its effective degrees of freedom; the K0..K3 covariance with each entry's unit."""
    root = ET.fromstring(dcc.dcc_document(issued))
    cfl = issued.certified.result["cfl_mm"]
    quantity = root.find(".//dcc:quantity[@refType='camcal_calibratedFocalLength']", NS)
    described = quantity.find("dcc:description/dcc:content", NS).text
    dof = cfl["effective_dof"]
    expected = "infinite effective degrees of freedom" if dof is None else f"effective degrees of freedom {dof:.1f}"
    assert described.startswith(expected) and f"k = {cfl['coverage_factor']:.2f}" in described
    matrix = root.find(".//dcc:quantity[@refType='camcal_coefficientCovariance']/si:realListXMLList", NS)
    values = matrix.find("si:valueXMLList", NS).text.split()
    units = matrix.find("si:unitXMLList", NS).text.split()
    assert len(values) == len(units) == 16
    assert units[0] == r"\one" and units[1] == r"\milli\metre\tothe{-2}" and units[5] == r"\milli\metre\tothe{-4}"
    assert units[15] == r"\milli\metre\tothe{-12}"
    covariance = issued.certified.result["coefficients"]["covariance"]
    assert float(values[5]) == pytest.approx(covariance[1][1])


def test_page_1_names_the_dcc_issued_with_the_pdf_by_its_file_and_sha256(issued, people, tmp_path):
    """#33, 3: the PDF names its DCC. Page 1 gives the file name the DCC is downloaded under and the SHA-256 of
    the DCC as issued (signed): that of the file the API answers, of the stored one, and of the one poppler's
    pdfdetach takes out of the PDF."""
    import hashlib
    import re
    import subprocess

    from tests.reports.test_certificate_pdf import pdf_pages_text

    first = " ".join(pdf_pages_text(bytes(issued.pdf), tmp_path)[0].split())
    api = APIClient()
    api.force_authenticate(people["reviewer"])
    response = api.get(reverse("api-certificate-dcc", args=[issued.number]))
    downloaded = response["Content-Disposition"].split('filename="')[1].rstrip('"')
    (tmp_path / "certificate.pdf").write_bytes(bytes(issued.pdf))
    subprocess.run(["pdfdetach", "-saveall", "-o", str(tmp_path), str(tmp_path / "certificate.pdf")], check=True)
    attached = (tmp_path / "dcc.xml").read_bytes()
    named = re.search(r"attached to this PDF as (\S+) and issued as (\S+): SHA-256 ([0-9a-f ]+)", first)
    assert named, first
    assert named.group(1) == "dcc.xml" and named.group(2) == downloaded == f"{issued.number}-rev0.dcc.xml"
    printed = named.group(3).replace(" ", "")[:64]
    assert printed == issued.dcc_sha256 == hashlib.sha256(response.content).hexdigest()
    assert printed == hashlib.sha256(attached).hexdigest() == hashlib.sha256(bytes(issued.dcc)).hexdigest()
    assert b"SignatureValue>" in attached  # the DCC as issued: signed


def test_the_verify_page_names_each_file_of_a_revision_by_the_other(issued, client):
    """Either file checks the other: the issued PDF, uploaded, is answered with its DCC's name and SHA-256 (the
    ones on its page 1); the issued DCC with its PDF's SHA-256. A file that is not as issued is answered
    with neither."""
    from django.core.files.uploadedfile import SimpleUploadedFile

    def lines(data: bytes) -> str:
        page = client.post(reverse("reports:verify-number"), {"pdf": SimpleUploadedFile("file", data)})
        assert page.status_code == 200
        return " ".join(page.content.decode().split())

    for_pdf, for_dcc = lines(bytes(issued.pdf)), lines(bytes(issued.dcc))
    assert "Genuine." in for_pdf and "Genuine." in for_dcc
    assert (f"Its DCC: {issued.number}-rev0.dcc.xml, SHA-256 {issued.dcc_sha256} (attached to the PDF as "
            "dcc.xml)") in for_pdf
    assert f"Issued with: the PDF of revision 0 of {issued.number}, SHA-256 {issued.sha256}" in for_dcc
    assert "Issued with" not in for_pdf and "Its DCC" not in for_dcc
    changed = lines(bytes(issued.pdf) + b"\n%")
    assert "Not genuine." in changed and issued.dcc_sha256 not in changed and "Its DCC" not in changed


# --- #33, items 2 and 5: a DCC machines can use -----------------------------------------------------------------

DOCUMENTED = Path(__file__).resolve().parents[2] / "docs" / "DCC.md"
CHECKER_RELEASE = r"^[a-zA-Z]{1}( )?([0-9]{1,3}\.){0,3}([0-9]{1,3})$"  # PTB's rule for dcc:release (dcc.sch)


def ref_types(root) -> set[str]:
    return {token for element in root.iter() for token in element.get("refType", "").split()}


@pytest.fixture
def offline(monkeypatch):
    """No connection leaves the process: a schema or rule that reached for the network would fail."""
    def refused(*args, **kwargs):
        raise OSError("offline: the DCC's checks fetch nothing")

    monkeypatch.setattr(socket.socket, "connect", refused)
    monkeypatch.setattr(urllib.request, "urlopen", refused)


def ptb_rules(document: bytes) -> dict[str, list]:
    """What PTB's rule checker (dcclib 0.4.0) reports on ``document``, by role: its Schematron rules (dcc.sch,
    compiled by the SchXslt it ships and run by Saxon) and its precompiled ones (dcc.svrl, what ``dcclib
    validate`` runs by default), each report as (rules, location, text)."""
    import dcclib.validation.schematron as schematron
    from dcclib.validation import SchematronValidator

    found = {"error": [], "warning": []}
    for rules, checker in (("dcc.sch", SchematronValidator.from_file(str(Path(schematron.CURRENT_DIR) / "schema"
                                                                          / "dcc.sch"))),
                           ("dcc.svrl", SchematronValidator.for_dcc())):
        result = checker.validate_str(document.decode("utf-8"))
        for report in [*result.failed_assertions, *result.successful_reports]:
            if report.role in found:
                found[report.role].append((rules, report.location, " ".join(report.text.split())))
    return found


def at(root, location: str):
    """The element a Schematron report's location names ("/Q{ns}name[1]/Q{ns}name[2]...")."""
    steps = re.findall(r"Q\{([^}]*)\}([^\[/]+)\[(\d+)\]", location)
    return root.find("/".join(["."] + [f"{{{ns}}}{name}[{index}]" for ns, name, index in steps[1:]]))


def in_signature(location: str) -> bool:
    return location.startswith("/Q{https://ptb.de/dcc}digitalCalibrationCertificate[1]/Q{http://www.w3.org/2000/"
                               "09/xmldsig#}Signature[1]/")


def test_ptbs_rule_checker_finds_no_error_in_an_issued_dcc_offline(issued, offline):
    """dcclib's checker on the DCC as issued (signed): no error from dcc.sch; from the precompiled dcc.svrl none
    but its "Empty element" on XML-DSig's algorithm elements, which XML-DSig defines empty (docs/DCC.md). The one
    warning left is the covariance's list of units, which differ (the rule's test holds for any list). Its XSD
    check (lxml, as dcclib's XsdValidator) passes on the shipped schemas, offline too."""
    from dcclib.validation import XsdValidator

    document = bytes(issued.dcc)
    found = ptb_rules(document)
    assert [e for e in found["error"] if e[0] == "dcc.sch"] == []
    outside = [e for e in found["error"] if not in_signature(e[1])]
    assert outside == []
    assert {e[2] for e in found["error"]} <= {"Empty element. You cannot have an empty element. You have to enter "
                                              "the necessary information here."}
    # each one an element of the XML signature that is empty, as XML-DSig has it (an Algorithm attribute only)
    flagged = [at(ET.fromstring(document), e[1]) for e in found["error"]]
    odd = [(element.tag, [child.tag for child in element], element.text) for element in flagged
           if not element.tag.startswith("{http://www.w3.org/2000/09/xmldsig#}") or len(element)
           or (element.text or "").strip()]
    assert flagged and odd == []
    # one warning from each rule set, both on the covariance's unit list
    assert sorted(e[0] for e in found["warning"]) == ["dcc.sch", "dcc.svrl"]
    assert len({e[1] for e in found["warning"]}) == 1 and found["warning"][0][1].endswith("/Q{https://ptb.de/si}"
                                                                                          "unitXMLList[1]")
    covariance = ET.fromstring(document).find(".//dcc:quantity[@refType='camcal_coefficientCovariance']", NS)
    assert len(set(covariance.find("si:realListXMLList/si:unitXMLList", NS).text.split())) > 1
    assert XsdValidator.from_file(str(dcc.SCHEMAS / "dcc_3_3_0.xsd")).validate_str(document.decode()).is_valid


def test_ptbs_rule_checker_sees_what_it_refuses(issued, settings, monkeypatch, offline):
    """The check above is not blind: the old country default and the old release format are each reported."""
    settings.LAB_COUNTRY = "XX"
    monkeypatch.setattr(dcc, "SOFTWARE_RELEASE", "2026.12")
    errors = [e[2] for e in ptb_rules(dcc.dcc_document(issued))["error"] if e[0] == "dcc.sch"]
    assert any("'XX' is not a valid country code" in e for e in errors)
    assert any("The release version '2026.12'" in e for e in errors)


def test_every_reftype_is_declared_with_the_laboratorys_namespace_and_documented(issued, client, settings):
    root = ET.fromstring(bytes(issued.dcc))
    used = ref_types(root)
    assert used and all(re.fullmatch(r"(camcal|basic)_[a-z][A-Za-z0-9]*", name) for name in used), used
    # no internal key (the document's "_mm", "_fc", "cfl") and no figure (an azimuth: 45, 135, ...) in a name; one
    # digit names a coefficient (K0) or sigma0
    assert not [name for name in used if re.search(r"[0-9]{2}|_|mm[A-Z]|Fc|cfl", name.split("_", 1)[1])]
    definitions = {d.find("dcc:namespace", NS).text: d for d in root.findall(
        "dcc:administrativeData/dcc:refTypeDefinitions/dcc:refTypeDefinition", NS)}
    ours = definitions["camcal"]
    link = ours.find("dcc:link", NS).text
    assert link == settings.SITE_URL.rstrip("/") + "/dcc/reftypes/"
    declared = set()
    for definition in definitions.values():
        said = definition.find("dcc:description/dcc:content", NS).text
        declared |= set(re.findall(rf"\b{definition.find('dcc:namespace', NS).text}_\w+", said))
    assert used == declared
    page = client.get(link.removeprefix(settings.SITE_URL.rstrip("/")))
    assert page.status_code == 200 and page["Content-Type"].startswith("text/markdown")
    text = page.content.decode()
    assert text == DOCUMENTED.read_text()
    assert {name for name in used if name.startswith("camcal_")} <= set(re.findall(r"\bcamcal_\w+", text))
    # and the documentation names exactly the refTypes the software writes
    assert set(re.findall(r"\bcamcal_(\w+)", text)) == set(dcc.REF_TYPES)


def test_the_azimuths_are_quantities_and_each_figure_has_its_reftype(issued):
    """The semi-diagonal a distortion table is for, and the tip's azimuth, are quantities of their own (a refType
    once held the azimuth); each as the certificate states it."""
    root = ET.fromstring(bytes(issued.dcc))
    result = issued.certified.result
    semi = root.findall(".//dcc:result[@refType='camcal_radialDistortionSemiDiagonal']", NS)
    expected = [e["azimuth_deg"] for e in result["distortion_semi_diagonals"] if e["azimuth_deg"] is not None]
    azimuths = [float(r.find("dcc:data/dcc:quantity[@refType='camcal_semiDiagonalAzimuth']/si:real/si:value",
                             NS).text) for r in semi]
    assert azimuths == expected and len(expected) == 4
    for entry, found in zip([e for e in result["distortion_semi_diagonals"] if e["azimuth_deg"] is not None], semi,
                            strict=True):
        values = found.find(".//dcc:quantity[@refType='camcal_radialDistortion']/si:realListXMLList/si:valueXMLList",
                            NS).text.split()
        assert [float(v) for v in values] == [round(row["mm"]["value"] * 1000, 1) + 0.0 for row in entry["distortion"]]
    tip = root.find(".//dcc:result[@refType='camcal_setupTip']/dcc:data", NS)
    azimuth = tip.find("dcc:quantity[@refType='camcal_setupTipAzimuth']/si:real", NS)
    stated = result["tipping"]["azimuth"]
    assert float(azimuth.find("si:value", NS).text) == round(stated["value"], 1)
    assert float(azimuth.find("si:expandedUnc/si:uncertainty", NS).text) == round(stated["expanded_uncertainty"], 1)
    assert azimuth.find("si:unit", NS).text == r"\degree"
    angle = tip.find("dcc:quantity[@refType='camcal_setupTipAngle']/si:real/si:value", NS)
    assert float(angle.text) == round(result["tipping"]["epsilon_deg"]["value"] * 60, 1)


def test_the_effective_degrees_of_freedom_stand_beside_k_as_numbers(issued):
    """#33's done-when: beside each k, the effective degrees of freedom it comes from, machine-readable."""
    root = ET.fromstring(bytes(issued.dcc))
    result = issued.certified.result
    meta = "dcc:measurementMetaData/dcc:metaData[@refType='camcal_effectiveDegreesOfFreedom']"
    cfl = root.find(".//dcc:quantity[@refType='camcal_calibratedFocalLength']", NS)
    number = cfl.find(f"{meta}/dcc:data/dcc:quantity/si:real", NS)
    assert float(number.find("si:value", NS).text) == pytest.approx(result["cfl_mm"]["effective_dof"], rel=1e-12)
    assert number.find("si:unit", NS).text == r"\one"
    mean = root.find(".//dcc:result[@refType='camcal_radialDistortionMean']//dcc:quantity"
                     "[@refType='camcal_radialDistortion']", NS)
    rows = result.get("distortion_at_angles") or result["distortion"]
    listed = mean.find(f"{meta}/dcc:data/dcc:quantity/si:realListXMLList/si:valueXMLList", NS)
    if all(row["mm"].get("effective_dof") is not None for row in rows):
        assert [float(v) for v in listed.text.split()] == pytest.approx([row["mm"]["effective_dof"] for row in rows])
    factors = mean.find("si:realListXMLList/si:expandedUncXMLList/si:coverageFactorXMLList", NS).text.split()
    assert len(factors) == len(rows)
    every = root.findall(".//dcc:quantity/si:real/si:expandedUnc/../..", NS)
    assert every and all(q.find(meta, NS) is not None for q in every)  # every U's k has its own


def test_the_software_is_declared_in_ptbs_release_format(issued):
    root = ET.fromstring(bytes(issued.dcc))
    made_by = root.find("dcc:administrativeData/dcc:dccSoftware/dcc:software", NS)
    assert re.match(CHECKER_RELEASE, made_by.find("dcc:release", NS).text)
    used = {s.find("dcc:name/dcc:content", NS).text: s for s in root.findall(
        "dcc:measurementResults/dcc:measurementResult/dcc:usedSoftware/dcc:software", NS)}
    assert set(used) == {dcc.SOFTWARE, "numpy", "scipy"}
    for name in ("numpy", "scipy"):
        release = used[name].find("dcc:release", NS).text
        assert re.match(CHECKER_RELEASE, release)
        assert importlib.metadata.version(name).startswith(release.removeprefix("v"))
    assert dcc._release("2.3.1rc1") == "v2.3.1" and dcc._release("2026.12") == "v12"


def test_the_accreditation_is_stated_only_where_the_laboratory_has_one(issued, settings):
    root = ET.fromstring(dcc.dcc_document(issued))
    assert root.find(".//dcc:statement[@refType='camcal_accreditation']", NS) is None
    assert root.find(".//dcc:calibrationLaboratoryCode", NS) is None
    settings.LAB_ACCREDITATION_BODY, settings.LAB_ACCREDITATION_NUMBER = "DAkkS", "D-K-12345-01-00"
    document = dcc.dcc_document(issued)
    dcc.validate(document)
    root = ET.fromstring(document)
    assert root.find(".//dcc:calibrationLaboratory/dcc:calibrationLaboratoryCode", NS).text == "D-K-12345-01-00"
    statement = root.find(".//dcc:statement[@refType='camcal_accreditation']", NS)
    assert statement.find("dcc:reference", NS).text == "D-K-12345-01-00"
    assert statement.find("dcc:respAuthority/dcc:name/dcc:content", NS).text == "DAkkS"


def test_the_addresses_are_structured_as_far_as_they_are_recorded(issued, settings):
    """The laboratory's parts from its settings, the customer's from its record as the snapshot takes it at
    issue; the address as printed always, in dcc:further."""
    from calibration.models import Customer
    from reports.services import snapshot

    settings.LAB_STREET, settings.LAB_POST_CODE, settings.LAB_CITY = "2 Optics Way", "12345", "Calibration City"
    Customer.objects.filter(pk=issued.customer_id).update(address="Hangar 4\nAirport Road 7\n80331 Munich",
                                                          street="Airport Road 7", post_code="80331", city="Munich",
                                                          country="DE")
    issued.snapshot = snapshot(issued.calibration)  # what an issue now takes (not saved)
    document = dcc.dcc_document(issued)
    dcc.validate(document)
    root = ET.fromstring(document)

    def parts(contact) -> dict:
        return {child.tag.split("}")[1]: (child.text or child.find("dcc:content", NS).text).strip()
                for child in contact.find("dcc:location", NS)}

    lab = parts(root.find(".//dcc:calibrationLaboratory/dcc:contact", NS))
    assert lab == {"street": "2 Optics Way", "postCode": "12345", "city": "Calibration City",
                   "countryCode": settings.LAB_COUNTRY, "further": settings.LAB_ADDRESS}
    customer = parts(root.find("dcc:administrativeData/dcc:customer", NS))
    assert customer == {"street": "Airport Road 7", "postCode": "80331", "city": "Munich", "countryCode": "DE",
                        "further": "Hangar 4\nAirport Road 7\n80331 Munich"}


def test_a_customer_country_must_be_an_iso_code(db):
    from django.core.exceptions import ValidationError

    from calibration.models import Customer

    with pytest.raises(ValidationError, match="'XX' is not an ISO 3166-1 alpha-2"):
        Customer(name="Nowhere", country="XX").full_clean()
    Customer(name="Somewhere", country="FR").full_clean()


def test_the_calibrators_and_comparators_traceability_are_references(issued):
    """The calibration certificate of the collimator angles and the comparator's, as dcc:certificate and
    identifications: issuer, number, dates, SHA-256, and whether the calibration's day lies in its validity."""
    from calibration.models import Calibration
    from equipment.models import CalibratorConfiguration
    from tests.factories import a_comparator

    configuration = CalibratorConfiguration.objects.get(pk=issued.calibration.configuration_id)
    root = ET.fromstring(bytes(issued.dcc))
    calibrator = root.find(".//dcc:measuringEquipments/dcc:measuringEquipment", NS)
    certificate = calibrator.find("dcc:certificate[@refType='camcal_calibratorTraceability']", NS)
    assert certificate.find("dcc:referralID", NS).text == configuration.certificate_number == "MC-2025-17"
    assert certificate.find("dcc:value", NS).text == configuration.certificate_sha256 != ""
    assert configuration.certificate_issuer in certificate.find("dcc:referral/dcc:content", NS).text
    ids = {i.get("refType"): i.find("dcc:value", NS).text for i in calibrator.findall(
        "dcc:identifications/dcc:identification", NS)}
    assert ids["camcal_calibratorConfiguration"] == configuration.sha256
    assert ids["camcal_calibratorTraceability"] == "MC-2025-17"

    comparator = a_comparator()  # its certificate in force 2026-01-15 to 2027-01-15
    Calibration.objects.filter(pk=issued.calibration_id).update(comparator=comparator)
    issued.refresh_from_db()
    record = comparator.certificates.get()
    entry = [e for e in ET.fromstring(dcc.dcc_document(issued)).findall(".//dcc:measuringEquipment", NS)
             if "Comparator" in e.find("dcc:name/dcc:content", NS).text][0]
    found = entry.find("dcc:certificate[@refType='camcal_equipmentCertificate']", NS)
    assert found.find("dcc:referralID", NS).text == record.number and found.find("dcc:value", NS).text == record.sha256
    day = issued.calibration.calibrated_on
    assert found.find("dcc:inValidityRange", NS).text == str(record.calibrated_on <= day <= record.calibration_due
                                                             ).lower() == "true"
    numbers = {i.get("refType"): i.find("dcc:value", NS).text for i in entry.findall(
        "dcc:identifications/dcc:identification", NS)}
    assert numbers == {"camcal_serialNumber": comparator.serial, "camcal_equipmentCertificate": record.number}
    # a calibration after its certificate fell due (readiness blocks it; the DCC would say so)
    import datetime

    Calibration.objects.filter(pk=issued.calibration_id).update(calibrated_on=datetime.date(2027, 2, 1))
    issued.refresh_from_db()
    late = [e for e in ET.fromstring(dcc.dcc_document(issued)).findall(".//dcc:measuringEquipment", NS)
            if "Comparator" in e.find("dcc:name/dcc:content", NS).text][0]
    assert late.find("dcc:certificate/dcc:inValidityRange", NS).text == "false"


def test_the_uuid_is_kept_with_the_revision_named_on_page_1_and_the_number_read_from_the_identifications(
        issued, tmp_path):
    from reports import signing
    from tests.reports.test_certificate_pdf import pdf_pages_text

    root = ET.fromstring(bytes(issued.dcc))
    assert root.find(".//dcc:uniqueIdentifier", NS).text == issued.dcc_uuid.urn
    # without its white space: the line may wrap anywhere in the identifier, after "urn:uuid:" too
    first = "".join(pdf_pages_text(bytes(issued.pdf), tmp_path)[0].split())
    assert f"itsuniqueidentifier{issued.dcc_uuid.urn}" in first
    found = signing.examine(bytes(issued.dcc))
    assert (found.number, found.revision) == (issued.number, 0) and found.genuine_signature


def test_a_dcc_issued_with_the_old_identifier_still_verifies_as_its_revision(issued, client):
    """A revision issued before the UUID: its DCC (3.2.0) states "CAL-YYYY-NNNN-revN" and identifications without
    refTypes. Stored as such a revision's, the verify page finds it genuine by its bytes, and names its revision
    from its signed content when the bytes around it differ."""
    import hashlib

    from django.core.files.uploadedfile import SimpleUploadedFile

    from common import storage
    from reports import signing
    from reports.models import Certificate

    root = ET.fromstring(dcc.dcc_document(issued))
    root.set("schemaVersion", "3.2.0")
    root.find(".//dcc:coreData/dcc:uniqueIdentifier", NS).text = f"{issued.number}-rev0"
    for identification in root.findall(".//dcc:coreData/dcc:identifications/dcc:identification", NS):
        identification.attrib.pop("refType")
    old = signing.signed_dcc(ET.tostring(root, encoding="utf-8", xml_declaration=True))
    digest = hashlib.sha256(old).hexdigest()
    name = storage.name_for("certificates", digest, ".dcc.xml")
    storage.put(name, old, digest)
    Certificate.objects.filter(pk=issued.pk).update(dcc_stored_as=name, dcc_sha256=digest)

    def verdict(data: bytes) -> str:
        page = client.post(reverse("reports:verify-number"), {"pdf": SimpleUploadedFile("file", data)})
        return " ".join(page.content.decode().split())

    assert "Genuine." in verdict(old) and f"Issued: byte-identical to revision 0 of {issued.number}" in verdict(old)
    found = signing.examine(old + b"\n")  # after the document element: outside what is signed
    assert found.genuine_signature and (found.number, found.revision) == (issued.number, 0)
    assert f"its signed content is revision 0 of {issued.number}, but its bytes are not those issued" in verdict(
        old + b"\n")


def test_a_dcc_of_the_release_before_is_read_against_its_own_schema_and_names_its_revision(db, offline):
    """tests/reports/data/dcc-3.2.0-demo.xml: the demo's DCC as the release before #33 issued it (3.2.0, D-SI
    2.1.0, "CAL-2026-0001-rev0", signed by that run's demo key). It validates against 3.2.0, not 3.3.0, and the
    verify page's examination names its revision from its identifier."""
    from reports import signing

    old = (Path(__file__).parent / "data" / "dcc-3.2.0-demo.xml").read_bytes()
    assert dcc.schema_version(old) == "3.2.0"
    dcc.validate(old)
    assert not dcc._schema("3.3.0").is_valid(old.decode())
    found = signing.examine(old)
    assert found.kind == "dcc" and found.intact and not found.trusted  # another laboratory's key, as far as we know
    assert (found.number, found.revision) == ("CAL-2026-0001", 0)
    with pytest.raises(dcc.DccInvalid, match="schemaVersion 9.9.9"):
        dcc.validate(old.replace(b'schemaVersion="3.2.0"', b'schemaVersion="9.9.9"', 1))
