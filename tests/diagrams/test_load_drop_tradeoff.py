"""The load drop against the margins (diagrams.load_drop_tradeoff, ``elastic-hinf tradeoff``).

Physics checked: the load drop's tip displacement settles with the slowest MIMO pole above 1 Hz
(the link mode near the transmission zeros of G), so its 5 % settling time is close to the single
mode's ln(20) / decay. Measured on the built-in arm (Drake linearizations), decay bounds
2 / 2.5 / 3 / 4 / 5 1/s: load drop 1.41 / 1.23 / 1.03 / 0.85 / 0.75 s against ln(20)/decay
1.41 / 1.15 / 1.00 / 0.86 / 0.65 s, ratios 0.99-1.15 (docs/design.md, "Load drop against the
margins"); the tolerance band below is 0.8-1.3.
"""

import pytest
from numpy.testing import assert_allclose

from design.analysis.spec import DesignSpec
from design.analysis.verification import verify_feedback
from diagrams.cli import main
from diagrams.design_inputs import model_design_inputs
from diagrams.load_drop_tradeoff import TradeoffPoint, load_drop_tradeoff, summary
from systems.arm_parameters import assist_arm

SINGLE_MODE_RATIO = (0.8, 1.3)


@pytest.fixture(scope="module")
def default_point():
    di = model_design_inputs()
    arm = assist_arm()
    (p,) = load_drop_tradeoff(di.G0, di.w_delta, di.resonance_range_hz, di.models, arm, arm, bounds=(2.0,))
    return di, p


def test_default_bound_point_is_its_controllers_verification(default_point):
    di, p = default_point
    # an independent verification of the point's own controllers on the same models
    v = verify_feedback(p.feedback, di.models, DesignSpec())
    assert_allclose(p.phase_margin_deg, [m.phase_margin_deg for m in v.margins[0]], rtol=1e-12)
    assert_allclose(p.min_decay_rate, min(v.min_decay_rate), rtol=1e-12)
    assert_allclose(p.step_settling_s, v.settling_time_s, rtol=1e-12)
    assert p.misses == tuple(sorted({m.name for m in v.misses}))
    assert p.min_decay_rate >= 2.0 or "min_decay_rate" in p.misses


def test_load_drop_settles_with_the_slowest_pole(default_point):
    _, p = default_point
    lo, hi = SINGLE_MODE_RATIO
    assert lo * p.single_mode_settling_s <= p.load_drop_s <= hi * p.single_mode_settling_s
    # a payload kept on slows the link mode (transmission zero 5.08 Hz at 1.25 1/s -> 3.5 Hz at 0.57)
    assert p.load_drop_payload_s > p.load_drop_s


def _point(bound, drop, misses=()):
    return TradeoffPoint(bound, (22.0, 30.0), (70.0, 62.0), (0.4, 0.7), 1.0, bound, (0.45, 0.6), drop,
                         drop + 0.5, tuple(misses), 100, 1.0)


def test_summary_names_the_fastest_met_design_and_the_cost_of_one_second():
    cost = ("max_complementary_db", "phase_margin_deg")
    pts = [_point(2.0, 1.41), _point(3.0, 1.03), _point(4.0, 0.85, cost)]
    s = summary(pts)
    assert s[0].startswith("fastest load drop meeting every target of the spec: 1.03 s (decay bound 3 1/s")
    assert "from decay bound 4 1/s on (0.85 s); it costs max_complementary_db, phase_margin_deg" in s[1]
    assert summary([_point(2.0, 1.41, ("x",))]) == [
        "no design of the study meets every target of the spec",
        "no design of the study settles the load drop within 1 s"]


@pytest.mark.parametrize("bounds", ["2,x", "0", "-1,2", "nan"])
def test_bad_bounds_are_refused_before_any_work(tmp_path, capsys, bounds):
    model = tmp_path / "missing.json"  # never read: the bounds are checked first
    assert main(["tradeoff", str(model), "--out", str(tmp_path / "o"), f"--bounds={bounds}"]) == 2
    assert "bounds" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_report_section_has_the_table_figure_and_summary(tmp_path):
    from diagrams.report.tradeoff import tradeoff_section

    pts = [_point(2.0, 1.41), _point(4.0, 0.85, ("phase_margin_deg",))]
    lines = tradeoff_section(pts, tmp_path, tmp_path)
    rows = [ln for ln in lines if ln.startswith("| 2 |") or ln.startswith("| 4 |")]
    assert len(rows) == 2 and "0.85" in rows[1] and "phase_margin_deg" in rows[1]
    assert (tmp_path / "fig9_tradeoff.png").stat().st_size > 0
    assert (tmp_path / "fig9_tradeoff.csv").read_text().count("\n") == 3
    assert any("within 1 s from decay bound 4 1/s on (0.85 s)" in ln for ln in lines)
    assert "reproduce --tradeoff" in " ".join(tradeoff_section([], tmp_path, tmp_path))
