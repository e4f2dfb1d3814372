"""Decision rules and statements of conformity (ISO/IEC 17025 7.8.6, ILAC-G8:09/2019): simple acceptance
(w = 0) and guarded acceptance (w = U), each limit judged "conforms", "does not conform" or "cannot be
decided at this uncertainty", printed with the rule and its risk basis; no specification, no statement."""

import math
import subprocess

import numpy as np
import pytest
from django.urls import reverse

from calibration import services as lab
from calibration.models import Specification
from common.numbers import expanded
from reports import services
from reports.certification import certified_figures
from reports.conformity import CONFORMS, DOES_NOT_CONFORM, UNDECIDED, decide, statements
from tests.factories import PASSWORD, accepted, new_calibration


def pdf_text(pdf: bytes, tmp_path) -> str:
    path = tmp_path / "c.pdf"
    path.write_bytes(pdf)
    return " ".join(subprocess.run(["pdftotext", str(path), "-"], capture_output=True, check=True,
                                   text=True).stdout.split())


@pytest.mark.parametrize("value, simple, guarded", [
    (9.0, CONFORMS, CONFORMS),            # inside the limit 10 by more than U = 0.5
    (9.8, CONFORMS, UNDECIDED),           # inside, within the guard band
    (10.2, DOES_NOT_CONFORM, UNDECIDED),  # outside, within U of the limit
    (10.6, DOES_NOT_CONFORM, DOES_NOT_CONFORM),
])
def test_each_rule_judges_a_value_against_an_upper_limit(value, simple, guarded):
    assert decide(value, 0.5, upper=10.0, rule="simple") == simple
    assert decide(value, 0.5, upper=10.0, rule="guarded") == guarded
    # the same against a lower limit, mirrored
    assert decide(-value, 0.5, lower=-10.0, rule="guarded") == guarded


def test_guarded_acceptance_at_w_U_falsely_accepts_at_most_2_5_percent_of_out_of_limit_values():
    """Known truth: true values spread across a limit, each measured with Gaussian noise of u and judged
    with U = 1.96 u; of the true values beyond the limit, guarded acceptance accepts under 2.5 % (2.5 % for
    those at the limit), simple acceptance half of those at the limit (seeded; within 4 sampling sd)."""
    rng = np.random.default_rng(20261217)
    u, limit = 1.0, 10.0
    true = rng.uniform(limit - 4 * u, limit + 4 * u, 200_000)
    measured = true + rng.normal(0.0, u, true.size)
    beyond = true > limit
    for rule, bound in (("guarded", 0.025), ("simple", 0.5)):
        accepted_ = np.array([decide(m, 1.96 * u, upper=limit, rule=rule) == CONFORMS for m in measured])
        false_accept = accepted_[beyond].mean()
        at_limit = accepted_[beyond & (true < limit + 0.05 * u)].mean()
        assert false_accept < bound, (rule, false_accept)
        near = (beyond & (true < limit + 0.05 * u)).sum()
        expected = 0.5 if rule == "simple" else 0.025  # at the limit: the risk each statement names
        assert abs(at_limit - expected) < 4 * math.sqrt(expected * (1 - expected) / near), (rule, at_limit)


@pytest.fixture
def two_plates(lab_setup, people):
    return new_calibration(lab_setup, user=people["tech"], plates=("1A", "2B"), fiducials=True)


def specify(calibration, user, **limits):
    return lab.specification_record(calibration=calibration, user=user,
                                    fields={"rule": limits.pop("rule"), "agreed_with": "Aero Survey, order 77",
                                            **limits})


@pytest.mark.parametrize("rule, verdict", [("simple", "Conforms"), ("guarded", "Cannot be decided at this "
                                                                                "uncertainty")])
def test_a_cfl_inside_the_guard_band_is_printed_with_each_rule(two_plates, people, tmp_path, rule, verdict):
    document = certified_figures(two_plates)
    cfl, u_cfl = document["cfl_mm"]["value"], expanded(document["cfl_mm"])
    specify(two_plates, people["tech"], rule=rule, cfl_max_mm=cfl + u_cfl / 2, distortion_max_um=500.0)
    certificate = services.certificate_issue(calibration=accepted(two_plates, people), user=people["signatory"],
                                             password=PASSWORD)
    text = pdf_text(bytes(certificate.pdf), tmp_path)
    assert "Statement of conformity" in text
    # the CFL and its U as the results print them (issue #31, 4), the limit as the specification states it
    assert f"≤ {cfl + u_cfl / 2:.4f} mm" in text and f"{cfl:.3f} mm ± {u_cfl:.3f}" in text
    # the CFL is the one figure inside its guard band: only guarded acceptance leaves it undecided
    assert ("Cannot be decided at this uncertainty" in text) == (rule == "guarded")
    assert verdict in text
    assert ("ILAC-G8:09/2019, 4.2.2" if rule == "guarded" else "ILAC-G8:09/2019, 4.2.1") in text
    assert "agreed with Aero Survey, order 77" in text
    # the budget's point-of-symmetry column has its total, the root sum of squares of x and y (issue #22, 12)
    pos = certificate.certified.result["point_of_symmetry_mm"]
    total = math.hypot(pos["x"]["standard_uncertainty"], pos["y"]["standard_uncertainty"])
    path = tmp_path / "layout.pdf"
    path.write_bytes(bytes(certificate.pdf))
    layout = subprocess.run(["pdftotext", "-layout", str(path), "-"], capture_output=True, check=True,
                            text=True).stdout
    combined = next(line for line in layout.splitlines() if line.strip().startswith("Combined"))
    assert combined.split()[-1] == f"{total * 1000:.1f}", combined  # in µm, as every distortion (#31, 4)
    # the largest distortion, far inside 500 um, conforms by either rule
    assert "Largest |distortion|" in text and text.count("Conforms") >= 1


def test_the_ppa_offset_and_the_awar_are_judged_and_an_unknown_one_is_undecided(two_plates, people):
    document = certified_figures(two_plates)
    ppa = document["fiducials"]["ppa_mm"]
    offset = math.hypot(ppa["x"]["value"], ppa["y"]["value"])
    spec = Specification(calibration=two_plates, rule="guarded", agreed_with="x", ppa_offset_max_mm=0.010,
                         resolving_power_min_lpmm=30.0)
    found = {s.figure: s for s in statements(spec, document, awar_lpmm=None)}
    ppa_statement = found["PPA from the fiducial centre"]
    assert ppa_statement.value == pytest.approx(offset, abs=1e-12) and ppa_statement.unit == "mm"
    assert ppa_statement.verdict == decide(offset, ppa_statement.expanded_uncertainty, upper=0.010, rule="guarded")
    assert found["AWAR"].verdict == UNDECIDED and "no AWAR" in found["AWAR"].note
    assert statements(spec, document, awar_lpmm=25.0)[1].verdict == DOES_NOT_CONFORM
    assert statements(None, document) == []


def test_no_specification_no_statement(issued, tmp_path):
    assert "Statement of conformity" not in pdf_text(bytes(issued.pdf), tmp_path)


def test_the_specification_page_records_refuses_and_is_copied_into_a_revision(calibration, people, client):
    client.force_login(people["tech"])
    url = reverse("calibration:specification", args=[calibration.pk])
    response = client.post(url, {"rule": "guarded", "agreed_with": "Aero Survey"})
    assert response.status_code == 400 and "A specification states at least one limit." in response.content.decode()
    response = client.post(url, {"rule": "guarded", "agreed_with": "Aero Survey", "cfl_min_mm": "153.0",
                                 "cfl_max_mm": "152.0"})
    assert response.status_code == 400 and "below its lower limit" in response.content.decode()
    assert not Specification.objects.exists()
    response = client.post(url, {"rule": "simple", "agreed_with": "Aero Survey", "cfl_min_mm": "150",
                                 "cfl_max_mm": "156"})
    assert response.status_code == 302
    page = client.get(calibration.get_absolute_url()).content.decode()
    assert "Simple acceptance (w = 0), agreed with Aero Survey" in page and 'id="conformity"' in page
    certificate = services.certificate_issue(calibration=accepted(calibration, people), user=people["signatory"],
                                             password=PASSWORD)
    assert client.get(url).status_code == 302  # an issued calibration's specification no longer changes
    revision = services.amendment_open(certificate=certificate, user=people["tech"], reason="a wrong limit")
    copied = revision.specification
    assert (copied.rule, copied.cfl_min_mm, copied.cfl_max_mm) == ("simple", 150.0, 156.0)
