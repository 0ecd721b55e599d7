"""Eqs (28)-(31): the frequency-domain comparison, checked against independent computations."""

import control
import numpy as np
import pytest

from design.control.law import block_diagonal
from diagrams.monte_carlo.sensitivity import SensitivityStudy, mimo_response
from diagrams.pid_tuning import tune_pid
from systems.arm_parameters import assist_arm
from systems.uncertain_parameters import sample_parameter_set
from tests.support.fixture_design import fixture_design

TS = 0.004


@pytest.fixture(scope="module")
def study():
    nominal = assist_arm()
    return SensitivityStudy(fixture_design(na=7, ts=TS), tune_pid(nominal, TS), nominal)


def test_vectorized_response_equals_python_control(study):
    G, Gp = study.plants(sample_parameter_set(assist_arm(), 5, 0))
    omega = study.omega[::40]
    for sys in (G, Gp, study.H_fb, study.R):
        ref = np.asarray(sys(np.exp(1j * omega * TS))).reshape(sys.noutputs, sys.ninputs, -1)
        ref = np.moveaxis(ref, -1, 0)
        got = mimo_response(sys, omega)
        # per frequency, relative to the largest element: small off-diagonal entries beside a large
        # diagonal one carry the conditioning of either evaluation
        scale = np.abs(ref).max(axis=(1, 2), keepdims=True)
        assert np.all(np.abs(got - ref) <= 1e-8 * scale)


def test_perfect_model_inversion_tracks_exactly(study):
    r = study.evaluate(assist_arm())
    assert r.inversion_stable and r.preview_stable
    assert np.max(r.sigma_s1) < 1e-9  # S1 = (I + G'R)^-1 (I - G' G'_0^-1) = 0
    np.testing.assert_allclose(r.sigma_t1, 1.0, rtol=1e-9)  # T1 = I


def test_preview_sensitivity_peak_matches_an_independent_hinf_norm(study):
    """S2 and T2 as state-space interconnections, norms by slycot ab13dd (Hamiltonian method)."""
    p = sample_parameter_set(assist_arm(), 11, 3)
    r = study.evaluate(p)
    G, _ = study.plants(p)
    n = 2
    Dz = block_diagonal([control.ss(control.tf([1.0], [1.0] + [0.0] * study.anticipation, TS))] * n, TS)
    eye = control.ss(np.zeros((0, 0)), np.zeros((0, n)), np.zeros((n, 0)), np.eye(n), TS)
    S_fb = control.feedback(eye, G * study.H_fb)
    SG = control.feedback(G, study.H_fb)  # (I + G H_fb)^-1 G, with G's rigid poles inside the loop
    T_fb = control.feedback(G * study.H_fb, np.eye(n))
    S2 = S_fb * Dz - SG * study.H_ff
    T2 = SG * study.H_ff + T_fb * Dz
    for sys, peak in ((S2, r.s2_peak_db), (T2, r.t2_peak_db)):
        ref = 20 * np.log10(control.norm(control.minreal(sys, verbose=False), "inf", tol=1e-8))
        assert peak == pytest.approx(ref, abs=0.05), (peak, ref)  # grid max within 0.05 dB (~0.6 %)


def test_inversion_sensitivity_matches_a_slycot_frequency_sweep(study):
    p = sample_parameter_set(assist_arm(), 11, 4)
    r = study.evaluate(p)
    _, Gp = study.plants(p)
    n = 2
    eye = control.ss(np.zeros((0, 0)), np.zeros((0, n)), np.zeros((n, 0)), np.eye(n), TS)
    S_r = control.feedback(eye, Gp * study.R)
    idx = np.argsort(r.sigma_s1)[-20:]  # around the peak
    w = study.omega[idx]
    z = np.exp(1j * w * TS)
    sr = np.moveaxis(np.asarray(S_r(z)).reshape(n, n, -1), -1, 0)
    gp = np.moveaxis(np.asarray(Gp(z)).reshape(n, n, -1), -1, 0)
    _, Gp0 = study.plants(assist_arm())
    gp0 = np.moveaxis(np.asarray(Gp0(z)).reshape(n, n, -1), -1, 0)
    s1 = sr @ (np.eye(n) - gp @ np.linalg.inv(gp0))
    np.testing.assert_allclose(r.sigma_s1[idx], np.linalg.svd(s1, compute_uv=False)[:, 0], rtol=1e-7)


def test_an_unstable_loop_reports_infinite_peaks():
    nominal = assist_arm()
    pid = tune_pid(nominal, TS)
    wild = type(pid)(gains=tuple(type(g)(kp=g.kp * 40, ki=g.ki, kd=g.kd * 40, tf=g.tf) for g in pid.gains),
                     sample_time=TS)
    r = SensitivityStudy(fixture_design(na=7, ts=TS), wild, nominal).evaluate(nominal)
    assert not r.inversion_stable and r.s1_peak_db == np.inf and r.t1_peak_db == np.inf


@pytest.mark.slow
def test_default_design_has_no_peak_near_nyquist():
    """With W2_ff's high-frequency effort term, the nominal preview loop's sigma_max(S2) and
    sigma_max(T2) stay below 6 dB up to Nyquist (without it: 20 dB at 100-125 Hz)."""
    from design.control.pipeline import design_controllers
    from diagrams.design_inputs import model_design_inputs

    nominal = assist_arm()
    inputs = model_design_inputs(nominal)
    design = design_controllers(inputs.G0, inputs.w_delta, inputs.resonance_range_hz)
    r = SensitivityStudy(design, tune_pid(nominal, TS), nominal).evaluate(nominal)
    assert r.preview_stable
    assert r.s2_peak_db < 6.0 and r.t2_peak_db < 6.0, (r.s2_peak_db, r.t2_peak_db)


def test_plant_side_without_the_design_then_combined_equals_evaluate(study):
    """reproduce evaluates each set's plant side (G, G', the inversion-based loop) beside the design
    with a study that has no design, in a worker process, and combines it with H_fb, H_ff later:
    the result is evaluate's, bit for bit."""
    import pickle
    from multiprocessing.reduction import ForkingPickler

    import diagrams.parallel  # noqa: F401 - registers StateSpace with multiprocessing's pickler

    nominal = assist_arm()
    plant_only = SensitivityStudy(None, tune_pid(nominal, TS), nominal)
    sets = [sample_parameter_set(nominal, 5, k) for k in range(2)]
    sides = pickle.loads(ForkingPickler.dumps(plant_only.plant_batch(sets)))
    for p, joined in zip(sets, study.combine_batch(sides), strict=True):
        whole = study.evaluate(p)
        for name in ("omega", "sigma_s1", "sigma_t1", "sigma_s2", "sigma_t2"):
            np.testing.assert_array_equal(getattr(joined, name), getattr(whole, name))
        assert joined.inversion_stable == whole.inversion_stable
        assert joined.preview_stable == whole.preview_stable
    with pytest.raises(ValueError, match="no preview design"):
        plant_only.combine(sides[0])
    failed = study.combine_batch([RuntimeError("plant side failed")])
    assert isinstance(failed[0], RuntimeError)
