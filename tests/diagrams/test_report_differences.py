"""The report's "where we differ" prose on the output step (Fig. 12), from a stand-in result."""

from types import MappingProxyType

from diagrams.report.differences import _output_step_sets


class _Outcome:
    def __init__(self, payload, settling):
        self.payload = payload
        self.step_settling_s = MappingProxyType({"preview_hinf": settling})


class _Result:
    def __init__(self, outcomes):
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
