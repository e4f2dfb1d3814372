"""The draft certificate is typeset once per state of what it shows (issue #22, 10): a second preview of an
unchanged calibration comes from the cache; any change to what it shows typesets it again."""

import pytest
from django.urls import reverse

from calibration import services as lab
from reports import pdf


@pytest.fixture
def typeset(monkeypatch):
    """Counts the drafts WeasyPrint typesets."""
    calls = []
    real = pdf._pdf

    def counted(html):
        calls.append(html)
        return real(html)

    monkeypatch.setattr(pdf, "_pdf", counted)
    return calls


def test_a_second_preview_of_an_unchanged_calibration_is_not_typeset_again(client, calibration, people, typeset):
    client.force_login(people["reviewer"])
    url = reverse("reports:preview", args=[calibration.pk])
    first = client.get(url)
    second = client.get(url)
    assert first.status_code == second.status_code == 200 and first["Content-Type"] == "application/pdf"
    assert second.content == first.content and len(typeset) == 1
    client.force_login(people["tech"])  # the same draft, whoever looks at it (a draft names no signatory)
    assert client.get(url).content == first.content and len(typeset) == 1


def test_a_change_to_what_the_draft_shows_typesets_it_anew(client, calibration, people, typeset):
    client.force_login(people["tech"])
    url = reverse("reports:preview", args=[calibration.pk])
    first = client.get(url).content
    lab.plate_reduce(plate=calibration.plates.get(), user=people["tech"], fit_min_deg=15, cfl_criterion="balanced")
    again = client.get(url).content
    assert len(typeset) == 2 and again != first and typeset[1] != typeset[0]
