"""The simulated identification loop: FRF against the ZOH-discretized linearization, the PD law,
the measurement model, and seeded parallel campaigns."""

import math

import numpy as np
import pytest

from design.identification.data import read_data_folder
from design.identification.excitation import ExcitationPlan
from design.identification.frf import frf_from_experiments
from diagrams.identification.experiments import (
    NOISE_FREE,
    Campaign,
    MeasurementNoise,
    campaign_batches,
    record_campaign,
    run_experiment,
    run_experiments,
)
from diagrams.identification.model import CompensatedArmModel, elastic_vector
from diagrams.loops.compensated_arm import equilibrium
from diagrams.scenario import Scenario
from systems.arm_parameters import assist_arm

ARM = assist_arm()
TS = 0.004


@pytest.mark.parametrize("q0", [(0.0, 0.0), (math.pi / 2, math.pi / 2)])
def test_noise_free_small_amplitude_frf_matches_zoh_linearization(tmp_path, q0):
    """Noise-free data, u of 1 rad/s^2 RMS: every element at every excited line within 1 % of
    the ZOH-discretized Drake linearization. N_p = 1024 (4.1 s) to keep the test short, so two
    periods are discarded: the slowest closed-loop pole (time constant 0.77 s) leaves 0.5 % of
    the start-up transient after one 4.1 s period, which shows on the small G_12."""
    plan = ExcitationPlan(period_samples=1024, n_realizations=2, input_rms=(1.0, 1.0), seed=3)
    record_campaign(Campaign(ARM, [q0], plan, n_periods=3, discard_periods=2, noise=NOISE_FREE), tmp_path,
                    max_workers=1)
    data = read_data_folder(tmp_path)
    est = frf_from_experiments(data.experiments, 1024, TS, 2)
    np.testing.assert_array_equal(est.lines, plan.lines)
    G = CompensatedArmModel(ARM, est.frequencies, TS)(elastic_vector(ARM), q0)
    rel = np.abs(est.G - G) / np.abs(G)
    assert rel.max() < 0.01, rel.max(axis=0)
    # and the continuous model without the hold would not match: the test can fail
    s = 2j * np.pi * est.frequencies
    Gc = CompensatedArmModel(ARM, est.frequencies, TS).continuous(elastic_vector(ARM), q0)
    Gc = np.stack([Gc(x) for x in s])
    assert np.max(np.abs(est.G - Gc) / np.abs(Gc)) > 0.05


def test_pd_law_zero_order_hold_and_quantization():
    N = 400
    ref = np.zeros((N, 2))
    ref[:, 1] = 0.01 * np.sin(2 * np.pi * 2.0 * np.arange(N) * TS)
    noise = MeasurementNoise(counts_per_revolution=2**12, noise_std=0.0)
    kp, kd = np.array([40.0, 30.0]), np.array([9.0, 7.0])
    t, r, u, theta = run_experiment(ARM, [0.3, -0.2], ref, kp, kd, TS, noise)
    np.testing.assert_array_equal(t, np.arange(N) * TS)
    np.testing.assert_array_equal(r, ref)
    q = 2 * np.pi / 2**12
    np.testing.assert_allclose(theta / q, np.round(theta / q), atol=1e-6)
    eq = equilibrium(ARM, [0.3, -0.2])
    e = eq.theta0 + r - theta
    expected = eq.u0 + kp * e + kd * np.vstack([np.zeros((1, 2)), np.diff(e, axis=0)]) / TS
    np.testing.assert_allclose(u, expected, rtol=1e-12, atol=1e-9)
    assert np.ptp(theta[:, 1]) > 0.004  # it follows the reference (PD bandwidth about 1 Hz)


def test_white_noise_level():
    N = 2000
    noise = MeasurementNoise(counts_per_revolution=0, noise_std=1e-3)
    _, _, _, theta = run_experiment(ARM, [0.0, 0.0], np.zeros((N, 2)), [40.0, 40.0], [9.0, 9.0], TS, noise,
                                    seed=4)
    dev = theta[500:] - equilibrium(ARM, [0.0, 0.0]).theta0
    np.testing.assert_allclose(dev.std(axis=0), 1e-3, rtol=0.1)
    _, _, _, theta2 = run_experiment(ARM, [0.0, 0.0], np.zeros((N, 2)), [40.0, 40.0], [9.0, 9.0], TS, noise,
                                     seed=4)
    np.testing.assert_array_equal(theta, theta2)


def test_parallel_campaign_equals_serial_and_is_seeded(tmp_path):
    plan = ExcitationPlan(period_samples=256, n_realizations=2, f_min=1.0, seed=1)
    camp = Campaign(ARM, [[0.0, 0.0]], plan, noise=MeasurementNoise(), seed=9)
    record_campaign(camp, tmp_path / "par", max_workers=2)
    record_campaign(camp, tmp_path / "ser", max_workers=1)
    names = sorted(p.name for p in (tmp_path / "ser").iterdir())
    assert len(names) == 5
    for name in names:
        assert (tmp_path / "par" / name).read_bytes() == (tmp_path / "ser" / name).read_bytes(), name
    other = Campaign(ARM, [[0.0, 0.0]], plan, noise=MeasurementNoise(), seed=10)
    record_campaign(other, tmp_path / "other", max_workers=1)
    other_bytes = (tmp_path / "other" / "c0_j0_r0.csv").read_bytes()
    assert other_bytes != (tmp_path / "ser" / "c0_j0_r0.csv").read_bytes()


def test_a_batch_of_experiments_equals_the_single_runs():
    """Three experiments (other configurations, joints, realizations, with quantization and noise)
    simulated as one batch give each single run's samples. Reference: run_experiment, one arm per
    diagram (the path of the campaign before batching). Tolerance 1e-12 relative; with fixed-step
    RK5 at Ts the batch shares no step-size decision, and the samples are in fact equal bit for
    bit (asserted too: a difference would show that the batched expressions changed order)."""
    plan = ExcitationPlan(period_samples=256, n_realizations=3, seed=4)
    cfg = Scenario().configuration_array
    tasks = [(0, 0, 0), (4, 1, 2), (6, 0, 1)]
    refs = [plan.reference_table(m, j, 2) for _, j, m in tasks]
    noise = MeasurementNoise()
    batch = run_experiments(ARM, [cfg[c] for c, _, _ in tasks], refs, plan.kp, plan.kd, TS, noise,
                            seeds=[[5, c, j, m] for c, j, m in tasks])
    for (c, j, m), ref, got in zip(tasks, refs, batch, strict=True):
        single = run_experiment(ARM, cfg[c], ref, plan.kp, plan.kd, TS, noise, seed=[5, c, j, m])
        for a, b in zip(got, single, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=0)
            np.testing.assert_array_equal(a, b)
        assert np.ptp(single[3][:, j]) > 1e-3  # the excited joint moved


def test_campaign_batches_split_evenly():
    assert campaign_batches(84, 2) == [range(0, 42), range(42, 84)]
    assert campaign_batches(5, 3) == [range(0, 2), range(2, 3), range(3, 5)]
    assert campaign_batches(2, 8) == [range(0, 1), range(1, 2)]


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="reference must have shape"):
        run_experiment(ARM, [0.0, 0.0], np.zeros(10), [1.0, 1.0], [1.0, 1.0], TS)
    with pytest.raises(ValueError, match="kp must be > 0"):
        run_experiment(ARM, [0.0, 0.0], np.zeros((10, 2)), [0.0, 1.0], [1.0, 1.0], TS)
    with pytest.raises(ValueError, match="references must be one or more tables of the same length"):
        run_experiments(ARM, [[0.0, 0.0]] * 2, [np.zeros((10, 2)), np.zeros((11, 2))], [1.0, 1.0], [1.0, 1.0],
                        TS)
    with pytest.raises(ValueError, match="counts_per_revolution"):
        MeasurementNoise(counts_per_revolution=-1)
    with pytest.raises(ValueError, match="discard_periods < n_periods"):
        Campaign(ARM, [[0.0, 0.0]], ExcitationPlan(), n_periods=1, discard_periods=1)


def test_a_failed_experiment_names_itself_and_leaves_no_manifest(tmp_path, monkeypatch, capsys):
    # one experiment of four diverges: the campaign names it (configuration, joint, realization)
    # and writes no manifest, and the command prints one line and exits with EXIT_RUN_FAILED
    import diagrams.identification.experiments as ident
    from diagrams.cli import EXIT_RUN_FAILED, main
    from diagrams.loops.closed_loop import SimulationDivergedError

    real = ident.run_experiments

    def diverging(params, q0s, refs, kp, kd, ts, noise, seeds):
        # the arm of (configuration 0, joint 2, realization 1) diverges, its batch goes on
        out = real(params, q0s, refs, kp, kd, ts, noise, seeds=seeds)
        failed = SimulationDivergedError(1.2, np.zeros(8), "state not finite")
        return [failed if list(s[1:]) == [0, 1, 1] else o for s, o in zip(seeds, out, strict=True)]

    monkeypatch.setattr(ident, "run_experiments", diverging)
    plan = ExcitationPlan(period_samples=256, n_realizations=2, seed=3)
    with pytest.raises(ident.CampaignError, match=r"configuration 0 .*joint 2, realization 1: "
                       r"SimulationDivergedError: simulation diverged at t = 1.2 s \(state not finite\).* "
                       r"\(1 of 4"):
        record_campaign(Campaign(ARM, [(0.0, 0.0)], plan, n_periods=2, discard_periods=1, noise=NOISE_FREE),
                        tmp_path / "lib", max_workers=1)
    assert not (tmp_path / "lib" / "manifest.json").exists()
    status = main(["experiment", "--out", str(tmp_path / "cli"), "--workers", "1", "--period-samples", "256",
                   "--realizations", "2", "--configurations", "nominal", "--periods", "2"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == EXIT_RUN_FAILED and len(err) == 1 and "joint 2, realization 1" in err[0]

    def raising(*args, **kwargs):  # a batch that fails as a whole fails each of its experiments
        raise RuntimeError("IdentificationController: sample 9 beyond the 9-sample tables")

    monkeypatch.setattr(ident, "run_experiments", raising)
    with pytest.raises(ident.CampaignError, match=r"configuration 0 .*joint 1, realization 0: RuntimeError: "
                       r"IdentificationController: sample 9 .*\(4 of 4 experiments failed\)"):
        record_campaign(Campaign(ARM, [(0.0, 0.0)], plan, n_periods=2, discard_periods=1, noise=NOISE_FREE),
                        tmp_path / "whole", max_workers=1)
