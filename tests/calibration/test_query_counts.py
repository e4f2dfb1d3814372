"""List pages and API lists make the same number of queries for 10 and 1,000 rows."""

import pytest
from django.db import connection
from django.test.utils import CaptureQueriesContext
from django.urls import reverse

from calibration.models import Calibration, Camera, Customer, Plate
from equipment.models import Calibrator

LIST_URLS = [
    "dashboard", "calibration:customers", "calibration:cameras", "calibration:calibrators",
    "calibration:calibrations", "api-customers", "api-cameras", "api-calibrators", "api-calibrations",
]


def populate(total: int, configuration):
    """Bring customers, cameras, calibrators and calibrations (with a plate each) up to ``total`` rows."""
    have = Customer.objects.count()
    start, count = have, total - have
    customers = Customer.objects.bulk_create(Customer(name=f"Customer {start + i}") for i in range(count))
    cameras = Camera.objects.bulk_create(
        Camera(customer=c, make="Make", model="M", serial=f"S{start + i}", nominal_focal_length_mm="152.4")
        for i, c in enumerate(customers)
    )
    # named to sort after the configured one, so the first page always holds it
    Calibrator.objects.bulk_create(Calibrator(name=f"Z calibrator {start + i}", serial=f"C{start + i}")
                                   for i in range(count))
    calibrations = Calibration.objects.bulk_create(Calibration(camera=c, configuration=configuration) for c in cameras)
    Plate.objects.bulk_create(Plate(calibration=c, label="1A") for c in calibrations)


@pytest.mark.parametrize("name", LIST_URLS)
def test_list_queries_do_not_grow_with_rows(client, technician, configuration, django_assert_num_queries, name):
    client.force_login(technician)
    url = reverse(name)
    populate(10, configuration)
    client.get(url)  # warm the session and caches
    with CaptureQueriesContext(connection) as ten:
        assert client.get(url).status_code == 200
    populate(1000, configuration)
    with django_assert_num_queries(len(ten)):
        response = client.get(url)
    assert response.status_code == 200
