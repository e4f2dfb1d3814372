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
