"""``manage.py reverify`` reproduces every certified figure, and lists any that would differ."""

from io import StringIO

import pytest
from django.core.management import call_command
from django.core.management.base import CommandError

from calibration.models import Reduction

# One issued certificate for the module: its tests recompute it, and change its figures only inside
# their own savepoint.
pytestmark = pytest.mark.usefixtures("certificate_world")


def run(*args):
    out = StringIO()
    try:
        call_command("reverify", *args, stdout=out)
        return 0, out.getvalue()
    except SystemExit as exit_:
        return exit_.code, out.getvalue()


def test_an_issued_certificate_is_reproduced(issued):
    status, out = run(issued.number)
    assert status == 0
    assert f"{issued.number}: every certified figure reproduced" in out
    assert run("--all")[0] == 0


def test_a_changed_figure_is_listed_and_the_status_is_1(issued):
    reduction = issued.reductions.get()
    result = reduction.result
    result["diameters"][0]["table8"][0]["compensated_mm"] += 0.0006  # beyond 0.0005 mm
    result["tipping"]["epsilon_deg"] += 0.00005  # within 0.0001 degree
    Reduction.objects.filter(pk=reduction.pk).update(result=result)
    status, out = run("--all")
    assert status == 1
    assert "plate 1A: diameters[0].table8[0].compensated_mm certified" in out
    assert "epsilon_deg" not in out
    assert "1 difference(s)" in out


def test_unknown_numbers_and_missing_arguments_are_refused(db):
    with pytest.raises(CommandError, match="no certificate CAL-1999-0001"):
        call_command("reverify", "CAL-1999-0001")
    with pytest.raises(CommandError, match="give --all or one or more"):
        call_command("reverify")


def test_staff_re_verify_a_certificate_from_its_page(client, issued, people):
    from django.urls import reverse

    from tests.factories import grant

    client.force_login(people["reviewer"])
    assert client.post(reverse("reports:reverify", args=[issued.number])).status_code == 403
    client.force_login(grant(people["reviewer"], "Auditor"))
    response = client.post(reverse("reports:reverify", args=[issued.number]), {"revision": "0"})
    assert response.status_code == 200
    page = response.content.decode()
    assert "Every certified figure was reproduced" in page and 'class="verdict-box good"' in page  # green


def test_a_changed_certified_figure_is_listed(issued):
    from calibration.models import CertifiedEvaluation

    evaluation = issued.certified
    result = evaluation.result
    result["cfl_mm"]["value"] += 0.0006
    CertifiedEvaluation.objects.filter(pk=evaluation.pk).update(result=result)
    status, out = run(issued.number)
    assert status == 1
    assert "plate all: certified.cfl_mm.value certified" in out and "1 difference(s)" in out


def test_an_evaluation_made_before_2_1_is_reproduced_by_its_own_method(issued):
    """A certificate issued by adjustment 2.0 (the angles grown by the Birge ratio, a decentring bound uniform
    on its disc) reproduces under today's code, which recomputes it by method "2.0"; labelled 2.1 it would not."""
    from calibration.models import CertifiedEvaluation
    from reports.certification import adjust, stated_fiducial_file

    evaluation = issued.certified
    inputs = dict(evaluation.inputs, version=[evaluation.inputs["version"][0], "2.0.0"], decentring_mm=0.004)
    plates = [(label, reduction, list(reduction.rtables.order_by("diameter")), stated_fiducial_file(entry))
              for entry in inputs["plates"] for label, reduction in [(entry[0], issued.reductions.get(pk=entry[1]))]]
    made_by_2_0 = adjust(plates[0][1].configuration, plates, inputs)
    CertifiedEvaluation.objects.filter(pk=evaluation.pk).update(inputs=inputs, result=made_by_2_0)
    assert run(issued.number)[0] == 0
    CertifiedEvaluation.objects.filter(pk=evaluation.pk).update(
        inputs=dict(inputs, version=[inputs["version"][0], "2.1.0"]))
    status, out = run(issued.number)
    assert status == 1 and "certified.cfl_mm.coverage_factor" in out
