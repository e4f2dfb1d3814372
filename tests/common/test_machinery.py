"""The machinery below the apps (common/), each piece through the code that uses it: the API's parser and
pagination, the client's address behind proxies, the audit hook without a log, stored files read back checked,
and the numbers as every page prints them."""

import pytest
from django.core.exceptions import ImproperlyConfigured
from django.test import RequestFactory
from django.urls import reverse
from rest_framework.test import APIClient

from calibration.models import Customer
from common import events, numbers, storage
from common.clients import client_address
from tests.factories import PASSWORD


@pytest.fixture
def api(technician):
    client = APIClient()
    token = client.post(reverse("api-token"), {"username": "tech", "password": PASSWORD}, format="json").json()
    client.credentials(HTTP_AUTHORIZATION=f"Token {token['token']}")
    return client


def test_the_api_refuses_a_nul_character_anywhere_in_its_json(api):
    for document in ({"name": "Aero\x00", "address": "Field 1"}, {"name": "Aero", "address": ["x\x00"]},
                     {"name": "Aero", "address": "Field 1", "nested\x00": 1}):
        response = api.post(reverse("api-customers"), document, format="json")
        assert response.status_code == 400, document
        assert "NUL character" in response.json()["detail"]
    assert not Customer.objects.exists()
    assert api.post(reverse("api-customers"), {"name": "Aero", "address": "Field 1"}, format="json"
                    ).status_code == 201


@pytest.mark.parametrize("page", ["0", "-1", "1.0", "", "one", "١"])
def test_a_page_is_a_whole_number_from_1(api, page):
    response = api.get(reverse("api-customers"), {"page": page})
    assert response.status_code == 404 and "whole number from 1" in response.json()["detail"]


def test_the_first_page_reads(api):
    assert api.get(reverse("api-customers"), {"page": "1"}).status_code == 200


def test_the_client_is_what_the_nearest_trusted_proxy_saw(settings):
    request = RequestFactory().get("/", REMOTE_ADDR="10.0.0.2",
                                   HTTP_X_FORWARDED_FOR="6.6.6.6, 198.51.100.7, 10.0.0.1")
    settings.TRUSTED_PROXY_COUNT = 0
    assert client_address(request) == "10.0.0.2"  # no proxy trusted: the header is the client's own words
    settings.TRUSTED_PROXY_COUNT = 1
    assert client_address(request) == "10.0.0.1"
    settings.TRUSTED_PROXY_COUNT = 2
    assert client_address(request) == "198.51.100.7"
    settings.TRUSTED_PROXY_COUNT = 4  # fewer hops than proxies: the header did not come through them all
    assert client_address(request) == "10.0.0.2"
    settings.TRUSTED_PROXY_COUNT = 1
    spoofed = RequestFactory().get("/", REMOTE_ADDR="10.0.0.2", HTTP_X_FORWARDED_FOR="not-an-address")
    assert client_address(spoofed) == "10.0.0.2"
    assert client_address(None) == ""


def test_an_event_with_no_audit_log_installed_is_refused_not_lost(monkeypatch):
    monkeypatch.setattr(events._installed, "installed", None)
    with pytest.raises(ImproperlyConfigured, match="No audit log is installed"):
        events.record(events.EventKind.RECORD, data={"action": "lost?"})


def test_a_stored_file_reads_back_only_as_it_was_stored(db):
    name, digest = storage.store("tests", b"r-table bytes", ".csv")
    assert storage.read(name, digest) == b"r-table bytes"
    assert name.endswith(".csv") and digest in name
    with pytest.raises(Exception, match="SHA-256|sha256|digest"):
        storage.read(name, "0" * 64)


@pytest.mark.parametrize(("value", "printed"), [
    (153.28549, "153.285"), (-0.0004, "0.000"), (-0.0006, "\u22120.001"), (None, "–"), ("", "–")])
def test_a_length_prints_to_0_001_mm_with_a_true_minus(value, printed):
    assert numbers.mm(value) == printed


def test_the_numbers_the_certificate_prints():
    assert numbers.um(0.00123) == "1.2" and numbers.minutes(0.5) == "30.0" and numbers.deg(-1.23456) == "\u22121.2346"
    assert numbers.beta(7.5) == "7.5" and numbers.beta(7.25) == "7.250"
    assert numbers.expanded({"standard_uncertainty": 0.002}) == 0.004  # before adjustment 2.0: k = 2
    assert numbers.expanded({"standard_uncertainty": 0.002, "expanded_uncertainty": 0.0041}) == 0.0041
    assert numbers.basis({"coverage_factor": 2.02, "effective_dof": 38.4}) == "k\u00a0=\u00a02.02, ν\u00a0=\u00a038"
    assert numbers.basis({"coverage_factor": 2.3, "effective_dof": 8.27}).endswith("8.3")
    assert numbers.notation("u(rho) in degC, sigma0^2") == "u(ρ) in °C, σ̂₀²"
    assert numbers.unit("mm^-2") == "mm⁻²" and numbers.sci(-2.2461e-7) == "\u22122.2461e\u221207"
