"""The Digital Calibration Certificate (issue #21, part 1): PTB's DCC 3.2.0 with D-SI 2.1.0, validated offline by
xmlschema (a validator we did not write) against the schemas shipped in reports/schemas/."""

import xml.etree.ElementTree as ET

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
    real = root.find(".//dcc:result[@refType='camera_cfl']//si:real", NS)
    return (float(real.find("si:value", NS).text), float(real.find("si:expandedUnc/si:uncertainty", NS).text),
            float(real.find("si:expandedUnc/si:coverageFactor", NS).text))


def test_an_issued_certificates_dcc_validates_and_states_the_certified_cfl(issued, settings):
    document = dcc.dcc_document(issued)
    dcc.validate(document)
    schema = dcc._schema()
    assert schema.is_valid(document.decode()) and schema.version == "3.2.0"
    cfl = issued.certified.result["cfl_mm"]
    value, expanded, k = cfl_of(document)
    # as the PDF states them: to 0.001 mm (#30, 8)
    assert value == round(cfl["value"], 3) and expanded == round(cfl["expanded_uncertainty"], 3)
    assert k == pytest.approx(cfl["coverage_factor"])
    root = ET.fromstring(document)
    assert root.find(".//dcc:uniqueIdentifier", NS).text == f"{issued.number}-rev0"
    assert root.find(".//dcc:respPerson/dcc:mainSigner", NS).text == "true"
    serial = root.find(".//dcc:item/dcc:identifications/dcc:identification/dcc:value", NS).text
    assert serial == issued.snapshot["camera"]["serial"]
    specimen = root.find(".//dcc:statement[@refType='camera_specimen']", NS)
    assert (specimen is not None) == settings.LAB_DEMO  # a demo lab's DCC says what its PDF prints
    settings.LAB_DEMO = not settings.LAB_DEMO
    flipped = ET.fromstring(dcc.dcc_document(issued)).find(".//dcc:statement[@refType='camera_specimen']", NS)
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
    quantity = root.find(".//dcc:result[@refType='camera_cfl']//dcc:quantity", NS)
    described = quantity.find("dcc:description/dcc:content", NS).text
    dof = cfl["effective_dof"]
    expected = "infinite effective degrees of freedom" if dof is None else f"effective degrees of freedom {dof:.1f}"
    assert described.startswith(expected) and f"k = {cfl['coverage_factor']:.2f}" in described
    matrix = root.find(".//dcc:quantity[@refType='camera_coefficientCovariance']/si:realListXMLList", NS)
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
