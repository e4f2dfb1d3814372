"""Re-verification's rules, each held by a test that fails when it is broken (the mutants of reports/reverify.py
that tests/reports/test_reverify.py lets through: scripts/mutate.py): ``_compare`` of crafted figures, and
``_stated_configuration`` of stand-ins that carry only what it reads (the whole command on an issued certificate
is tests/reports/test_reverify.py's)."""

import math
from types import SimpleNamespace

from reports.reverify import TOLERANCE_DEG, TOLERANCE_MM, _compare, _stated_configuration


def compared(certified, fresh):
    return [(path, c, "nan" if math.isnan(r) else r) for path, c, r in _compare(certified, fresh)]


def test_every_number_is_compared_by_its_path_through_dicts_and_lists():
    certified = {"cfl_mm": {"value": 152.0}, "diameters": [{"r_mm": [1.0, 2.0]}, {"r_mm": [3.0]}]}
    fresh = {"cfl_mm": {"value": 152.001}, "diameters": [{"r_mm": [1.0, 2.001]}, {"r_mm": [3.0]}]}
    assert compared(certified, fresh) == [("cfl_mm.value", 152.0, 152.001), ("diameters[0].r_mm[1]", 2.0, 2.001)]
    assert compared(7.0, 7.001) == [("", 7.0, 7.001)]  # a bare number: the path is empty
    assert compared([1.0], [1.001]) == [("[0]", 1.0, 1.001)]


def test_a_number_missing_from_the_recomputation_is_listed_as_nan():
    certified = {"a_mm": 1.0, "list": [1.0, 2.0], "nested": {"b_mm": 3.0}, "text": 4.0, "gone": [5.0],
                 "now_a_dict": [6.0]}
    fresh = {"list": [1.0], "nested": [3.0], "text": "4.0", "now_a_dict": {"0": 6.0}}
    assert compared(certified, fresh) == [("a_mm", 1.0, "nan"), ("list[1]", 2.0, "nan"), ("nested.b_mm", 3.0, "nan"),
                                          ("text", 4.0, "nan"), ("gone[0]", 5.0, "nan"), ("now_a_dict[0]", 6.0, "nan")]
    assert compared({"n": 2}, {"n": 2}) == []  # an int is a number too
    assert compared({"n": 2}, {}) == [("n", 2.0, "nan")]


def test_booleans_and_strings_are_not_figures():
    assert compared({"ok": True, "name": "K1", "rows": [False]}, {"ok": False, "name": "K2", "rows": [True]}) == []


def test_lengths_are_compared_to_half_a_micrometre_and_angles_to_a_ten_thousandth_of_a_degree():
    assert (TOLERANCE_MM, TOLERANCE_DEG) == (0.0005, 0.0001)
    assert compared({"x_mm": 0.0}, {"x_mm": 0.0005}) == []  # at the tolerance: the same figure
    assert compared({"x_mm": 0.0}, {"x_mm": -0.0005}) == []
    assert compared({"x_mm": 0.0}, {"x_mm": 0.00051}) == [("x_mm", 0.0, 0.00051)]
    assert compared({"x_mm": 1.0}, {"x_mm": 0.99949}) == [("x_mm", 1.0, 0.99949)]
    assert compared({"e": {"tip_deg": 0.0}}, {"e": {"tip_deg": 0.0001}}) == []
    assert compared({"e": {"tip_deg": 0.0}}, {"e": {"tip_deg": 0.00011}}) == [("e.tip_deg", 0.0, 0.00011)]
    assert compared({"e": {"tip_deg": 0.0}}, {"e": {"tip_deg": 0.0004}}) == [("e.tip_deg", 0.0, 0.0004)]
    assert compared({"e": {"tip_mm": 0.0}}, {"e": {"tip_mm": 0.0004}}) == []  # a length: within


def test_inputs_and_geometry_must_come_back_exactly():
    for name in ("beta_deg", "fit_min_deg", "orientation_deg", "t"):
        assert compared({"p": [{name: 10.0}]}, {"p": [{name: 10.0 + 2e-9}]}) == [(f"p[0].{name}", 10.0, 10.0 + 2e-9)]
        assert compared({"p": [{name: 10.0}]}, {"p": [{name: 10.0 + 5e-10}]}) == []
        assert compared({name: 10.0}, {name: 10.0 + 2e-9}) == [(name, 10.0, 10.0 + 2e-9)]
    assert compared({"beta_deg_mean": 10.0}, {"beta_deg_mean": 10.00005}) == []  # another name: its tolerance


def certificate(stated, reductions, certified=None):
    """A stand-in of a certificate with what ``_stated_configuration`` reads: the snapshot's configuration id,
    the configurations of its reductions and of its certified evaluation."""
    rows = [SimpleNamespace(configuration_id=c) for c in reductions]
    evaluation = SimpleNamespace(inputs={"configuration": [certified, "calibrator.csv"]}) if certified else None
    return SimpleNamespace(snapshot={"configuration": {"id": stated}} if stated else {}, certified=evaluation,
                           reductions=SimpleNamespace(all=lambda: rows))


def stated_differences(*args, **kwargs):
    return [(d.plate, d.path, d.certified, d.recomputed) for d in _stated_configuration(certificate(*args, **kwargs))]


def test_the_stated_configuration_is_the_one_of_every_reduction_and_of_the_certified_figures():
    assert stated_differences(3, [3, 3], certified=3) == []
    assert stated_differences(3, [3, 5]) == [("all", "stated calibrator configuration", 3.0, 5.0)]
    assert stated_differences(3, [3], certified=7) == [("all", "stated calibrator configuration", 3.0, 7.0)]
    assert stated_differences(3, [4, 2], certified=9) == [("all", "stated calibrator configuration", 3.0, float(c))
                                                          for c in (2, 4, 9)]
    assert stated_differences(None, [4], certified=9) == []  # a snapshot from before it named one
