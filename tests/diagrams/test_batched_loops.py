"""Batched closed loops (ClosedLoop.run_batch): each arm of a batch is its single run, and an arm
that diverges is reported on its own while the others finish.

Reference values: ClosedLoop.run on a one-arm loop (the unbatched path) with the same true arm.
Tolerance 1e-12 relative to each signal's peak (the issue's bound); the batched expressions and
the per-arm matrix products are the single arm's, so the logs are in fact equal bit for bit, which
is asserted too.
"""

import numpy as np
import pytest

from diagrams.experiments import build_output_step_loop, build_tracking_loop
from diagrams.loops.closed_loop import SimulationDivergedError
from diagrams.pid_tuning import tune_pid
from diagrams.scenario import Experiments
from systems.arm_parameters import assist_arm
from systems.uncertain_parameters import sample_parameter_sets
from tests.support.fixture_design import coupled_law, fixture_design

NOMINAL = assist_arm()
# the coupled law runs the remainder feedforward (systems/residual_feedforward.py), shared by the batch
CONTROLLERS = {"preview_hinf": fixture_design(), "preview_coupled": coupled_law(),
               "inversion_based": tune_pid(NOMINAL)}


def _assert_same_log(batch_log, single_log):
    assert batch_log.signals.keys() == single_log.signals.keys()
    np.testing.assert_array_equal(batch_log.times, single_log.times)
    for name, ref in single_log.signals.items():
        got = batch_log[name]
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.max(np.abs(ref)), err_msg=name)
        np.testing.assert_array_equal(got, ref, err_msg=name)


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_a_batch_of_three_arms_equals_three_single_runs(kind):
    """The first 3 s of experiment 1 (the low-frequency motion starts at 1 s) for three sampled
    arms (Section V-A sampler, seed 21)."""
    sets = sample_parameter_sets(NOMINAL, 3, seed=21)
    single = build_tracking_loop(CONTROLLERS[kind], NOMINAL, NOMINAL)
    batch = build_tracking_loop(CONTROLLERS[kind], NOMINAL, NOMINAL, arms=3)
    logs = batch.run_batch(3.0, sets)
    for p, log in zip(sets, logs, strict=True):
        ref = single.run(3.0, p)
        _assert_same_log(log, ref)
        assert log.plant_params == p
        assert np.ptp(ref["motor_angle"][:, 0]) > 0.1  # the arm followed the reference
    with pytest.raises(ValueError, match="use run_batch"):
        batch.run(1.0)
    with pytest.raises(ValueError, match="plant_params must be 3 ArmParameters"):
        batch.run_batch(1.0, sets[:2])


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_a_diverging_arm_is_reported_and_its_batch_mates_finish(kind):
    """Rotor inertias of 0.05 kg m^2 (80x below J1) make both loops unstable within 0.2 s."""
    bad = NOMINAL.replace(rotor_inertias=(0.05, 0.05))
    sets = [NOMINAL, bad, NOMINAL.with_payload(0.5)]
    single = build_output_step_loop(CONTROLLERS[kind], NOMINAL, NOMINAL)
    batch = build_output_step_loop(CONTROLLERS[kind], NOMINAL, NOMINAL, arms=3)
    step = Experiments().output_step.step(2)
    logs = batch.run_batch(1.0, sets, output_step=step)
    for a in (0, 2):
        _assert_same_log(logs[a], single.run(1.0, sets[a], output_step=step))
    assert isinstance(logs[1], SimulationDivergedError)
    with pytest.raises(SimulationDivergedError) as alone:
        single.run(1.0, bad, output_step=step)
    # the same first sample outside the bounds; the batch notices at the end of the 0.1 s chunk
    # (its numpy path yields NaN where the single arm's math.cos raises inside the chunk)
    first = str(alone.value).split("first logged sample outside the bounds: ")[1].split(";")[0]
    assert f"first logged sample outside the bounds: {first}" in str(logs[1])
    assert 0.0 < logs[1].time <= 0.2 + 1e-9


def test_a_coupled_loop_held_away_from_the_design_configuration_stays_at_rest():
    """The loop starts as if it had been holding the arm: with the remainder feedforward's rest
    output taken out of the integrators' holding input, max |e| over 1 s at q = (0.6, -0.4) rad
    is rounding (measured 4e-11 rad; 3.5e-6 rad without it)."""
    from diagrams.loops.preview import build_preview_loop
    from systems.references import hold

    log = build_preview_loop(CONTROLLERS["preview_coupled"], hold((0.6, -0.4)), NOMINAL).run(1.0, NOMINAL)
    assert np.max(np.abs(log.motor_error())) < 1e-9
