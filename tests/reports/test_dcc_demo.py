"""The demo's issued DCC (``load_demo``, as ``make run`` loads it), the fullest the seed data give: fiducial files on
both plates, so the PPA and the point of symmetry from the fiducial centre too. It states the demo's own real
country and the customer's address in its parts, is a SPECIMEN, and PTB's rule checker finds no error in it."""

import xml.etree.ElementTree as ET

import pytest
from django.core.management import call_command

from common.countries import is_country_code
from reports import dcc
from reports.models import Certificate
from tests.reports.test_dcc import NS, in_signature, offline, ptb_rules, ref_types  # noqa: F401 (a fixture)


@pytest.mark.usefixtures("offline")
def test_the_demos_dcc_states_a_real_country_is_a_specimen_and_passes_ptbs_rules(db, settings):
    call_command("load_demo", verbosity=0)
    issued = Certificate.objects.get()
    document = bytes(issued.dcc)
    dcc.validate(document)
    root = ET.fromstring(document)
    country = root.find(".//dcc:coreData/dcc:countryCodeISO3166_1", NS).text
    assert country == settings.LAB_COUNTRY == settings.LAB_DEMO_COUNTRY and is_country_code(country)
    assert root.find(".//dcc:statement[@refType='camcal_specimen']", NS) is not None
    location = root.find("dcc:administrativeData/dcc:customer/dcc:location", NS)
    assert (location.find("dcc:street", NS).text, location.find("dcc:countryCode", NS).text) == ("1 Airfield Road",
                                                                                                  "US")
    used = ref_types(root)
    assert {"camcal_ppaFromFiducialCentreX", "camcal_posFromFiducialCentreY", "camcal_posFromPpaX"} <= used
    found = ptb_rules(document)
    assert [e for e in found["error"] if e[0] == "dcc.sch" or not in_signature(e[1])] == []
