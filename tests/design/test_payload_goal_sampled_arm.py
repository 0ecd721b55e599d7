"""The cross payload goal (``elastic-hinf spec --payload-goal``) in the structured search, on a
fresh sampled arm whose default design carries link-mode cross terms.

Sampled arm 31337/0 (the Section V-A sampler, seed 31337, index 0; 0.30 kg mounted), identified
through ``elastic-hinf experiment`` and ``identify --arm`` with the reduced campaign of
tests/support/sampled_arms.py. Its per-configuration fits and resonance ranges are stored here,
so the test runs the search alone (~80-100 s) instead of the campaign as well.

Measured with the ``design`` command (docs/design.md, "Payload tracking goal"), joint 1 / 2:

| quantity | default spec | with the goal |
|---|---|---|
| r_i: the cross terms' factor on the 1 kg payload error, 0.1-2 Hz | 10.6 / 1.25 | 1.36 / 1.02 |
| experiment 1, 1 kg, high part, preview / inversion-based | 6.51 / 0.80 | 1.40 / 1.11 |
| asserted here | | r_i <= 1.5, every hard target met |
"""

import control
import numpy as np
import pytest

from design.analysis.spec import DesignSpec
from design.analysis.verification import verify_feedback
from design.blas import single_threaded_blas
from design.control import structured_feedback as sf
from design.control.siso_model import siso_approximation
from diagrams.design_inputs import configuration_models, tracking_payload_model
from diagrams.identification.model import with_flexible
from tests.design.test_polish_stage import CONFIGURATIONS
from tests.support.sampled_arms import declared_arm, draw_arm

pytestmark = pytest.mark.slow

TS = 0.004

IDENTIFIED = [  # [K (N m/rad), F_v (N m s/rad), F_vm (N m s/rad)] per configuration, model.json of the run
    [[702.3458641714951, 474.66407340833354], [1.8893507782921488, 0.4477063705437401],
     [36.1352011129071, 6.938427544192761]],
    [[698.5567894632363, 481.3868634995529], [1.9064098310861588, 0.5125116370929838],
     [36.021962991813346, 6.908614798931314]],
    [[700.6212699870928, 481.42758442347133], [1.882646253668287, 0.494718621458523],
     [36.04764996470539, 6.9205105195188]],
    [[704.7907690979125, 482.5469417820754], [2.012565003297322, 0.4479421556754721],
     [34.76485426621277, 6.49563677407333]],
    [[701.3011122253494, 482.4657668529073], [1.938570330016106, 0.5112227617098558],
     [34.992813280319524, 6.835536339282411]],
    [[701.4926894017094, 480.2215195277633], [1.9071279810498505, 0.48624376561387916],
     [35.58176895540489, 6.804750418149173]],
    [[702.3230943457123, 481.20791055514644], [1.9511962250479922, 0.48716074444424845],
     [35.19439422334794, 6.84688209686266]],
]
RESONANCE_RANGES_HZ = [[5.059660575963675, 6.010797168619674], [14.581746916373488, 22.736117927993437]]


def test_search_keeps_the_cross_terms_within_the_payload_goal_on_sampled_arm_31337_0():
    rigid = declared_arm(draw_arm(31337, 0))
    assert abs(rigid.payload - 0.3020218852444492) < 1e-12  # the arm of the stored run
    spec = DesignSpec().with_payload_goal()
    models = configuration_models(rigid, CONFIGURATIONS, IDENTIFIED)
    payload = tracking_payload_model(with_flexible(rigid, np.asarray(IDENTIFIED[0])), spec, CONFIGURATIONS[0])
    with single_threaded_blas():  # as design_structured_controllers runs the search
        joint_models = [siso_approximation(control.ss(models[0]), j) for j in range(2)]
        tuning = sf.tune_structured(models, joint_models, RESONANCE_RANGES_HZ, spec, TS, cross_feedback=True,
                                    payload=payload)
    assert tuning.cross is not None and tuning.payload_goal
    # recomputed independently of the search's own acceptance, on the dense grids
    v = verify_feedback(list(tuning.controllers), models, spec, cross=tuning.cross.discrete(TS),
                        payload=payload)
    assert v.met, [m.describe() for m in v.misses]
    assert len(v.cross_payload_ratio) == 2
    assert max(v.cross_payload_ratio) <= spec.soft_cross_payload_ratio, v.cross_payload_ratio
