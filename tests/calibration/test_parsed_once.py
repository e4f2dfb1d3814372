"""A stored file is parsed once (issue #23): at upload, its r-tables are kept as read, by their SHA-256, and no
page reads them again; re-verification reads every file again from the storage, checked by its SHA-256."""

from unittest import mock

from django.urls import reverse

from calibration import reduction as core
from calibration import selectors
from reports.reverify import reverify_certificate


def counting(function):
    calls = []

    def counted(*args, **kwargs):
        calls.append(kwargs.get("name"))
        return function(*args, **kwargs)

    return counted, calls


def pages(client, calibration):
    assert client.get(calibration.get_absolute_url()).status_code == 200  # its readiness compares the r-tables
    assert client.get(reverse("calibration:plate", args=[calibration.plates.get().pk])).status_code == 200


def test_pages_do_not_parse_the_uploaded_rtables_again(client, calibration, people):
    client.force_login(people["tech"])
    read_rtable, calls = counting(core.read_rtable)
    with mock.patch.object(selectors.core, "read_rtable", read_rtable):
        with selectors.from_storage():  # what every page view cost before: each file parsed again
            pages(client, calibration)
        assert sorted(set(calls)) == ["I-II.csv", "III-IV.csv"]
        calls.clear()
        for _ in range(2):
            pages(client, calibration)
    assert calls == []  # read at upload, kept by SHA-256: never read again by a page


def test_reverification_reads_every_file_again_from_the_storage(issued):
    read_rtable, calls = counting(core.read_rtable)
    with mock.patch.object(selectors.core, "read_rtable", read_rtable):
        assert reverify_certificate(issued) == []
    assert sorted(set(calls)) == ["I-II.csv", "III-IV.csv"]
