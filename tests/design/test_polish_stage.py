"""The polish stage of the structured search (design/control/structured_feedback.py, ``_refine``
against ``relaxed_spec``), on the one near miss found on fresh sampled arms.

Sampled arm 9090/1 (the Section V-A sampler, seed 9090, index 1; 0.50 kg mounted), identified
through ``elastic-hinf experiment`` and ``identify --arm`` with the reduced campaign of
tests/support/sampled_arms.py: its search (34689 candidates, cross terms) ended at score 0.0085
with every goal within its slack but both step settling times, which the dense verification
measured at 0.816 / 0.744 s against 0.5 s (the tail 5.04 % of the peak after 0.47 s, the band 5 %).
The search's end and the identified per-configuration parameters are stored here, so the test
runs the polish alone (~10 s) instead of the campaign and the whole search (~5 min).
"""

import control
import numpy as np
import pytest

from design.analysis.spec import DesignSpec
from design.analysis.verification import verify_feedback
from design.blas import single_threaded_blas
from design.control import structured_feedback as sf
from design.control.cross_feedback import CrossFeedback
from design.control.discretize import zoh
from diagrams.design_inputs import configuration_models
from tests.support.sampled_arms import declared_arm, draw_arm

TS = 0.004

CONFIGURATIONS = [(0.0, 0.0), (-np.pi / 2, 0.0), (np.pi / 2, 0.0), (0.0, -np.pi / 2), (0.0, np.pi / 2),
                  (-np.pi / 2, -np.pi / 2), (np.pi / 2, np.pi / 2)]

IDENTIFIED = [  # [K (N m/rad), F_v (N m s/rad), F_vm (N m s/rad)] per configuration, model.json of the run
    [[569.6118876004965, 674.2666376254789], [1.2900181488716471, 0.4881140882554091],
     [43.868146904195015, 4.043070443104276]],
    [[569.3202894534281, 673.1926595535052], [1.2552112415376644, 0.48404490025916136],
     [44.133746436999154, 4.074741590050055]],
    [[572.2385562436087, 673.4102028854438], [1.2888001566193361, 0.4605541995912651],
     [43.95540112656892, 4.045597152745605]],
    [[569.9466170154259, 667.046858638526], [1.2062623001364707, 0.48078292315181764],
     [44.01623808805889, 4.172260502638977]],
    [[571.7398109683063, 671.2165181232136], [1.280384702460707, 0.4738690815871312],
     [43.46740775405412, 4.025902764950448]],
    [[569.7056493732379, 670.6905964557692], [1.2486822618783116, 0.47331353249680125],
     [43.87269670934329, 4.138030671685694]],
    [[571.8467824827766, 668.876288213149], [1.2907063281661408, 0.463452483779198],
     [43.17201160348312, 3.992054489205696]],
]

SEARCH_END = [  # FeedbackShape per joint at the end of the search (design_tuning.json of the run)
    sf.FeedbackShape(28.017156694863026, 0.057244973461781506, 0.05754110548547337, 432.50347432285014,
                     299.5837289925265, 0.5334969456439312,
                     biquads=((4.017141719414593, 0.15867252189057673, 0.09501523065385803),
                              (32.24827256095374, 0.9233470852041603, 0.8269605181602899))),
    sf.FeedbackShape(23.780909470331824, 0.06754806120620148, 0.06762549455471432, 135.1079989510672,
                     213.50590877313516, 0.2569641544310972,
                     biquads=((5.477586013941365, 0.07489412288174152, 0.05002691981851919),
                              (4.3574506302799225, 0.410628669777312, 0.31600463009374763))),
]
SEARCH_END_CROSS = CrossFeedback(
    2, 3.777551151979023, (5018.13222875239, 2839.3121462616436),
    ((0, 1, -0.6731191610570711, -0.3157324774319419), (1, 0, 0.40510050876245995, 0.5490919123985377)))

SETTLING_MISS_S = (0.816, 0.744)
"""The dense verification's step settling times at the search's end (design.log of the run), s;
atol 1 sample (4 ms): the settling time is a sample index."""


@pytest.fixture(scope="module")
def near_miss():
    rigid = declared_arm(draw_arm(9090, 1))
    models = configuration_models(rigid, CONFIGURATIONS, IDENTIFIED)
    sampled = zoh(control.ss(models[0]), TS)
    controllers = tuple(sf.discrete_controller(s, sampled, j, TS) for j, s in enumerate(SEARCH_END))
    tuning = sf.StructuredTuning(shapes=tuple(SEARCH_END), controllers=controllers, score=0.0085,
                                 evaluations=34689, report={}, cross=SEARCH_END_CROSS, decay_bound=2.0)
    return models, tuning


def test_the_search_end_misses_only_the_settling_times(near_miss):
    models, tuning = near_miss
    hard = DesignSpec(soft_decay_rate=DesignSpec().min_decay_rate)
    v = sf._verification(tuning, models, hard, TS)
    assert {m.name for m in v.misses} == {"settling_time_s"}
    np.testing.assert_allclose(v.settling_time_s, SETTLING_MISS_S, atol=TS + 1e-9)


def test_polish_meets_the_spec_from_the_near_miss_of_sampled_arm_9090_1(near_miss):
    models, tuning = near_miss
    hard = DesignSpec(soft_decay_rate=DesignSpec().min_decay_rate)
    misses = sf._verification(tuning, models, hard, TS).misses
    with single_threaded_blas():  # as design_structured_controllers runs the search
        polished, evaluated, _ = sf._refine(tuning, models, sf.relaxed_spec(hard, misses), hard, "polish", TS,
                                         1000, 2000, (), None)
    # the count is the search's path (measured 2121 under OPENBLAS_CORETYPE=Prescott, fewer than 2000
    # under Haswell): the bound is the stage's SLSQP iterations, each a Jacobian of one evaluation
    # per variable and its point, plus a line search of up to 3 points
    size = sum(s.vector().size for s in tuning.shapes) + tuning.cross.vector().size
    budget = sf.SLSQP_ITERATIONS["mimo"] * (size + 1 + 3)
    assert polished is not None and tuning.evaluations < evaluated <= tuning.evaluations + budget
    assert polished.decay_bound == hard.min_decay_rate and polished.cross is not None
    # recomputed independently of the stage's own acceptance: the default spec on every configuration
    v = verify_feedback(list(polished.controllers), models, hard, cross=polished.cross.discrete(TS))
    assert v.met, [m.describe() for m in v.misses]
    assert max(v.settling_time_s) <= hard.settling_time_s
    assert min(v.min_decay_rate) >= hard.min_decay_rate
