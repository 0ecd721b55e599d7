"""The report's "where we differ" prose on the output step (Fig. 12), from a stand-in result."""

from types import MappingProxyType, SimpleNamespace

from design.analysis.spec import DesignSpec
from diagrams.report.design import spec_name
from diagrams.report.differences import _output_step_sets


class _Outcome:
    def __init__(self, payload, settling):
        self.payload = payload
        self.step_settling_s = MappingProxyType({"preview_hinf": settling})


class _Result:
    def __init__(self, outcomes, spec=None):
        self.scenario = SimpleNamespace(spec=DesignSpec() if spec is None else spec)
        slow = sum(o.step_settling_s["preview_hinf"] > 1.0 for o in outcomes)
        self.time_outcomes = outcomes + [None]  # a failed set is skipped
        self.time_summary = {"preview_hinf": {"step_settling_s": {"within_1s": len(outcomes) - slow,
                                                                   "sets": len(outcomes)}}}


def test_one_slow_set_is_named_with_its_payload():
    line = _output_step_sets(_Result([_Outcome(2.3, 1.26), _Outcome(1.1, 0.4), _Outcome(2.21, 0.9)]))[0]
    assert "2 of 3 uncertain sets" in line
    assert "the slower set carries 2.30 kg, the others at most 2.21 kg" in line


def test_several_slow_sets_give_their_payload_range():
    line = _output_step_sets(_Result([_Outcome(2.9, 1.5), _Outcome(2.4, 1.1), _Outcome(0.5, 0.3)]))[0]
    assert "the slower sets carry payloads of 2.40-2.90 kg, the others at most 0.50 kg" in line


def test_nothing_is_said_when_every_set_settles():
    assert _output_step_sets(_Result([_Outcome(2.9, 0.9)])) == []


def test_the_prose_says_what_the_runs_spec_covers_of_the_spread():
    outcomes = [_Outcome(2.9, 1.5), _Outcome(0.5, 0.3)]
    (default,) = _output_step_sets(_Result(outcomes))
    assert "optional spread item does (`elastic-hinf spec --spread`, then `reproduce --spec`" in default
    (spread,) = _output_step_sets(_Result(outcomes, DesignSpec().with_spread_item()))
    assert "This run's spec has the spread item on (Table II's bounds on corner models up to 3 kg and K, " \
        "F_v, F_vm +/-30 %" in spread
    assert "optional spread item" not in spread


def test_the_spec_is_named_by_what_it_changes():
    assert spec_name(DesignSpec()) == "the default spec"
    assert spec_name(DesignSpec(), article=False) == "default spec"
    changed = "the scenario's spec (payload_kg 3, parameter_spread 0.3 changed from the default)"
    assert spec_name(DesignSpec().with_spread_item()) == changed
    assert spec_name(DesignSpec().with_spread_item(), article=False) == changed


class _Settling:
    def __init__(self, t):
        self.settling_time = t


class _Experiments:
    payload = 1.0


class _Scenario:
    experiments = _Experiments()
    spec = DesignSpec()


class _Verification:
    settling_time_s = (0.468, 0.468)

    def __init__(self, decay):
        self.min_decay_rate = decay


class _LoadDropResult:
    """The fields the Fig. 9 prose reads: the load drop's settling per payload kept on, the
    scenario's payload, the verification's step settling and MIMO decay, no trade-off run."""

    scenario = _Scenario()
    tradeoff = ()

    def __init__(self, nominal_s, kept_s, decay):
        self.load_drop = {("preview_hinf", 0.0): _Settling(nominal_s),
                          ("preview_hinf", 1.0): _Settling(kept_s)}
        self.verification = _Verification(decay)


def test_load_drop_prose_states_the_design_decay_and_the_soft_goal():
    from diagrams.report.differences import _load_drop_settling

    (line,) = _load_drop_settling(_LoadDropResult(1.216, 2.116, (2.63, 2.61, 2.64)))
    assert "settles (5 %) in 1.22 s (nominal) and 2.12 s (1 kg kept on), not within 1 s" in line
    assert ("slowest MIMO pole decays at 2.61 1/s (the spec: at least 2 1/s, 2.5 1/s sought as a soft "
            "goal") in line
    assert "`elastic-hinf reproduce --tradeoff` measures it." in line
    assert _load_drop_settling(_LoadDropResult(0.9, 0.95, (3.1,))) == []  # within 1 s: nothing to say


def _table_ii(worst_s, worst_t, unstable, sets=100):
    """A Table II stand-in with only the preview row the paper-route prose reads."""
    from diagrams.monte_carlo.studies import TableII

    def cell(w):
        return {"worst": w, "median": w - 2.0, "best": w - 5.0, "spread": 5.0, "unstable_sets": unstable}
    row = {"S_max_db": cell(worst_s), "T_max_db": cell(worst_t), "S_band_db": cell(worst_s),
           "T_band_db": cell(worst_t)}
    return TableII({"preview_hinf": row, "inversion_based": row}, sets, 0)


def test_paper_route_prose_gives_its_peaks_or_its_unstable_sets():
    from diagrams.report.differences import _paper_route_peaks

    assert "gives 8.1 / 8.3 dB" in _paper_route_peaks(_table_ii(8.098, 8.341, 0))
    line = _paper_route_peaks(_table_ii(float("inf"), float("inf"), 100))
    assert "is unstable in 100 of 100 sets" in line and "inf /" not in line


def test_table_ii_has_the_paper_route_row_with_its_unstable_count():
    from diagrams.report.monte_carlo import PAPER_ROUTE_LABEL, _table_ii_rows

    ours, paper = _table_ii(9.5, 9.9, 0), _table_ii(float("inf"), float("inf"), 37)
    rows = _table_ii_rows(ours, paper)
    assert [r[0] for r in rows] == ["inversion-based (PID)", "preview H-inf",
                                    PAPER_ROUTE_LABEL + ", unstable in 37 of 100 sets"]
    # the paper's own column beside it is the preview H-inf's Table II (7.02 / 8.46 dB)
    assert rows[2][2] == 7.02 and rows[2][6] == 8.46
    assert len(_table_ii_rows(ours)) == 2


class _SetsResult:
    """The time-domain summary the Figs 11-12 prose reads, inversion-based numbers of
    `reproduce --seed 0` (worst high part 0.018 / 0.12 rad, median low part 4.66e-4 / 2.96e-3 rad)."""

    def __init__(self, high_worst, low_median):
        inv = {"high": {"max_abs_error_worst": [0.018, 0.12]},
               "low": {"max_abs_error_median": [4.66e-4, 2.96e-3]}}
        pre = {"high": {"max_abs_error_worst": high_worst}, "low": {"max_abs_error_median": low_median}}
        self.time_summary = {"preview_hinf": {"tracking": pre, "step_settling_s": {"sets": 20}},
                             "inversion_based": {"tracking": inv}}


def test_uncertain_set_misses_are_named_with_their_ratios_and_bounds():
    from diagrams.report.differences import _uncertain_sets_targets

    # reproduce --seed 0's preview numbers: 0.018 / 0.125 rad worst high, 1.03e-3 / 6.81e-3 median low
    line = _uncertain_sets_targets(_SetsResult([0.018, 0.125], [1.03e-3, 6.81e-3]))[0]
    assert "over the 20 uncertain sets" in line
    assert "high part worst max |e| 1.00x / 1.04x (joint 1 / 2; target <= 0.7x)" in line
    assert "low part median max |e| 2.21x / 2.30x (joint 1 / 2; target <= 1.5x)" in line
    # met on both parts: nothing to say
    assert _uncertain_sets_targets(_SetsResult([0.0125, 0.083], [6.9e-4, 4.4e-3])) == []
