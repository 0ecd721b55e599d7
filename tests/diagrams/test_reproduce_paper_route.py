"""reproduce goes on when the paper's four-block route cannot be designed on the run's model.

Regression of the suite under OPENBLAS_CORETYPE=Sandybridge (issue 30): on `reproduce --quick
--seed 3`'s identified model the four-block synthesis gave an H_fb whose slowest poles were the
complex pair -0.0647 +/- 0.0306j rad/s (the integral-action pole merged with its neighbour), the
isolation step raised "H_fb has no real pole to isolate", and the whole run exited 2 as if its
input were bad. The route is a comparison: the run now reports it and goes on.
"""

from types import SimpleNamespace

import control
import numpy as np

import diagrams.reproduce as reproduce
from design.analysis.margins import loop_margins
from design.control.weights import default_config
from diagrams.report.design import _route_failures, _table_one_rows

REASON = "H_fb has no real pole to isolate"


def test_a_refused_synthesis_is_a_route_failure_with_its_reason(monkeypatch):
    def refuse(*args, **kwargs):
        raise ValueError(REASON)

    monkeypatch.setattr(reproduce, "design_controllers", refuse)
    got = reproduce.paper_route_design(None, None, None, default_config(2), 7)
    assert got == reproduce.RouteFailure(REASON)
    both = reproduce._four_block_designs(None, None, None, None, 7, default_config(2))
    assert both == (reproduce.RouteFailure(REASON), reproduce.RouteFailure(REASON))


def _margins():
    return loop_margins(control.c2d(control.tf([100.0], [1.0, 10.0, 0.0]), 0.004))


def test_the_report_says_which_route_failed_and_leaves_its_rows_out():
    m = _margins()
    joint = SimpleNamespace(margins=m)
    ok = SimpleNamespace(joints=[joint, joint])
    r = SimpleNamespace(design=ok, verification=SimpleNamespace(worst=lambda i: m), pid_margins=[m, m],
                        design_four_block=reproduce.RouteFailure(REASON), design_frf=ok)
    labels = [row[0] for row in _table_one_rows(r)]
    assert not any(label.endswith("(ours, four-block)") for label in labels)
    assert sum("FRF-based W_Delta" in label for label in labels) == 2  # the other route's rows stay
    text = " ".join(_route_failures(r))
    assert f"could not be designed on this model: {REASON}" in text
    assert "FRF-based" not in text  # only the failed one is named
    assert np.isfinite(m.phase_margin_deg)
