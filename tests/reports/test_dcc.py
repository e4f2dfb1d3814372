"""The Digital Calibration Certificate (issue #21, part 1): PTB's DCC 3.2.0 with D-SI 2.1.0, validated offline by
xmlschema (a validator we did not write) against the schemas shipped in reports/schemas/."""

import xml.etree.ElementTree as ET

import pytest
import xmlschema
from django.urls import reverse
from rest_framework.test import APIClient

from reports import dcc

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
    assert abs(value - cfl["value"]) < 5e-5 and expanded == pytest.approx(cfl["expanded_uncertainty"])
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
