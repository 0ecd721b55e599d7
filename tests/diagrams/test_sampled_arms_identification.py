"""Identification of arms the project never saw, through the user's commands.

Eight arms of the Section V-A sampler (seed 2016, rigid +/-10 %, K, F_v, F_vm +/-30 %, payload
0-1 kg; :mod:`tests.support.sampled_arms`) go through ``elastic-hinf experiment --arm arm.json``
(the true arm, reduced campaign ``REDUCED_PLAN``: 7 configurations x 2 joints x 6 realizations
x 2 periods x 1024 samples) and ``elastic-hinf identify DIR --arm declared.json`` (true rigid
parameters and payload, catalogue K, F_v, F_vm as the starting point).

Measured relative errors of the nominal-configuration estimates, (identified - true) / true in %,
joint 1 / joint 2 (seeds: arms 2016, phases and noise 0; the runs are deterministic):

    arm  payload   K              F_v             F_vm
    0    0.91 kg   -0.08 / +0.01  +0.49 / +0.85   +0.06 / +0.08
    1    0.15 kg   +0.21 / -0.36  -0.27 / -2.65   -0.25 / +0.64
    2    0.05 kg   +0.01 / +0.01  +0.19 / +8.22   -0.32 / -0.98
    3    0.24 kg   -0.11 / +0.07  +0.91 / +1.17   +0.44 / -0.28
    4    0.00 kg   -0.03 / +0.77  +0.35 / -2.25   -0.03 / +0.49
    5    0.66 kg   -0.22 / +0.00  +0.00 / +2.37   -0.18 / +0.04
    6    0.39 kg   -0.18 / +0.26  +1.49 / +0.16   -0.05 / -0.18
    7    0.80 kg   +0.03 / -0.22  -0.63 / -0.31   -0.15 / +0.08
    worst          0.22 / 0.77    1.49 / 8.22     0.44 / 0.98

    default campaign (4096 samples per period, 4x the data):
    0    0.91 kg   -0.05 / +0.02  +0.41 / -0.19   -0.07 / +0.05
    4    0.00 kg   -0.20 / +1.64  +0.70 / +9.66   -0.36 / -0.72

K and F_vm come out within 1 %. F_v2 does not, with any campaign: the default one misses it by
9.7 % on arm 4, and identify's own standard error of F_v2 is 11-25 % of the value (link friction
of joint 2 barely shows in the motor-side FRF). Smaller plans were worse: 2 realizations x 1024
samples gave K2 +27 % and F_v2 +122 % on arm 4, 4 x 1024 gave K2 +2.8 %, 2 x 2048 gave F_v2 -16 %;
3 x 2048 (same cost as the plan) gave K <= 1.2 %, F_vm <= 1.5 %, F_v2 <= 7.2 %.

Tolerances: about 2.5x the worst measured error, rounded up, so that another noise draw or a
library update does not fail the test, while a broken fit (a wrong sign, a swapped joint, the
fit stuck at the catalogue start, which is 5-30 % away) does.

First resonance: the identified range (min, max over the seven configurations of the fitted
models) misses the true arm's first resonance at the extreme configurations by up to 0.31 %
(arm 4: true max 6.372 Hz, identified 6.353 Hz), since the range ends are estimates of the true
ends; tolerance 1 % (f ~ sqrt(K): half the K tolerance). The second resonance is off by 0.09 % at
most.
"""

import numpy as np
import pytest

from diagrams.loops.compensated_arm import linearize_compensated_arm
from diagrams.scenario import Scenario
from systems.arm_parameters import assist_arm
from systems.uncertain_parameters import FLEXIBLE_FIELDS, RIGID_FIELDS
from tests.support.sampled_arms import N_ARMS, RANGES, SEED, declared_arm, draw_arm

#: |identified / true - 1| allowed, per joint (see the table above).
TOLERANCE = {"K": (0.02, 0.02), "F_v": (0.05, 0.20), "F_vm": (0.03, 0.03)}
#: Relative widening of the identified resonance range that must contain the true resonances.
RESONANCE_TOLERANCE = 0.01


def test_declared_arm_is_the_true_rigid_model_with_catalogue_elastic_values():
    cat = assist_arm()
    for k in range(N_ARMS):
        arm = draw_arm(SEED, k)
        assert arm == draw_arm(SEED, k)
        assert RANGES.payload_kg[0] <= arm.payload <= RANGES.payload_kg[1]
        dec = declared_arm(arm)
        for f in (*RIGID_FIELDS, "link_lengths", "payload", "gravity"):
            assert getattr(dec, f) == getattr(arm, f), f
        for f in FLEXIBLE_FIELDS:
            assert getattr(dec, f) == getattr(cat, f), f
            assert getattr(arm, f) != getattr(cat, f), f


def test_experiment_compensator_is_the_declared_rigid_model():
    """``elastic-hinf experiment`` compensates with the arm of ``--arm`` (the true one); eq (4) reads
    only its rigid fields and rotor inertias, which the declared arm shares, so Sigma is the one a
    robot compensating with the declared rigid model would have."""
    arm = draw_arm(SEED, 0)
    dec = declared_arm(arm)
    for q in Scenario().configuration_array[[0, 6]]:
        own = linearize_compensated_arm(arm, q)
        declared = linearize_compensated_arm(arm, q, estimate=dec)
        for a, b in ((own.A, declared.A), (own.B, declared.B), (own.C, declared.C)):
            np.testing.assert_array_equal(a, b)


@pytest.mark.slow
def test_identified_elastic_parameters_match_the_sampled_arms(sampled_arm_runs):
    assert [r.index for r in sampled_arm_runs] == list(range(N_ARMS))
    misses = []
    for run in sampled_arm_runs:
        assert all(run.model.metadata["fit_success"]), f"arm {run.index}: a fit did not converge"
        assert len(run.model.configurations) == 7
        for name, errors in run.relative_errors().items():
            for j, (err, tol) in enumerate(zip(errors, TOLERANCE[name], strict=True)):
                if not abs(err) <= tol:
                    misses.append(f"arm {run.index} {name}[{j}]: {100 * err:+.2f} % "
                                  f"(tolerance {100 * tol} %)")
    assert not misses, "\n".join(misses)


@pytest.mark.slow
def test_identified_resonance_range_brackets_the_true_first_resonance(sampled_arm_runs):
    misses = []
    for run in sampled_arm_runs:
        lo, hi = run.model.resonance_range_hz[0]
        true_f1 = run.true_resonances_hz()[:, 0]
        for q, f in zip(run.model.configurations, true_f1, strict=True):
            if not lo * (1 - RESONANCE_TOLERANCE) <= f <= hi * (1 + RESONANCE_TOLERANCE):
                misses.append(f"arm {run.index} q = {q.tolist()}: true {f:.3f} Hz, "
                              f"identified [{lo:.3f}, {hi:.3f}] Hz")
    assert not misses, "\n".join(misses)


@pytest.mark.slow
def test_identification_checks_accept_every_acceptance_arm(sampled_arm_runs):
    """No false alarm: identify refused none of the eight clean campaigns (the run would have
    failed), and each model file carries a weighted fit residual below its limit."""
    from design.identification.checks import DUPLICATE_RATIO, FIT_RESIDUAL_LIMIT

    for run in sampled_arm_runs:
        md = run.model.metadata
        assert len(md["fit_residual"]) == 7 and max(md["fit_residual"]) <= FIT_RESIDUAL_LIMIT, (run.index, md)
        assert min(md["realization_agreement_min"]) > DUPLICATE_RATIO, (run.index, md)
