"""Section V campaigns: Table II summary, time-domain study through the campaign runner."""

from concurrent.futures import ThreadPoolExecutor
from types import SimpleNamespace

import numpy as np
import pytest

from diagrams.campaign import run_batched_campaign, run_campaign
from diagrams.monte_carlo.studies import TimeDomainStudy, table_ii, time_domain_summary
from diagrams.pid_tuning import tune_pid
from systems.arm_parameters import assist_arm
from systems.uncertain_parameters import sample_parameter_sets
from tests.support.fixture_design import fixture_design


def test_table_ii_summarizes_worst_median_spread_and_advantage():
    omega = 2 * np.pi * np.array([1.0, 10.0, 100.0])  # rad/s: two lines in the 50 Hz band, one above

    def result(a, b):
        stable2 = np.isfinite(b)
        def sig(peak):
            return np.array([10 ** ((peak - 6) / 20), 10 ** ((peak - 3) / 20), 10 ** (peak / 20)])

        return SimpleNamespace(s1_peak_db=a, t1_peak_db=a + 5, s2_peak_db=b, t2_peak_db=b + 1, omega=omega,
                               sigma_s1=sig(a), sigma_t1=sig(a + 5), sigma_s2=sig(b if stable2 else 0.0),
                               sigma_t2=sig(b + 1 if stable2 else 0.0), inversion_stable=True,
                               preview_stable=bool(stable2))

    res = [result(a, b) for a, b in ((10.0, 4.0), (12.0, 6.0), (11.0, np.inf))]
    t = table_ii(res)
    # below 50 Hz the peak is the 10 Hz line, 3 dB under the full-grid peak
    assert t.rows["inversion_based"]["S_band_db"]["worst"] == pytest.approx(9.0)
    assert t.rows["preview_hinf"]["T_band_db"]["unstable_sets"] == 1
    inv, pre = t.rows["inversion_based"], t.rows["preview_hinf"]
    assert inv["S_max_db"] == {"worst": 12.0, "median": 11.0, "best": 10.0, "spread": 2.0, "unstable_sets": 0}
    assert pre["S_max_db"]["worst"] == np.inf and pre["S_max_db"]["unstable_sets"] == 1
    assert inv["T_max_db"]["worst"] == 17.0
    assert t.advantage_db["S"] == -np.inf  # an unstable preview set destroys the advantage
    with pytest.raises(ValueError, match="at least one"):
        table_ii([])


@pytest.mark.slow
def test_time_domain_study_in_batches_on_a_process_pool_equals_single_sets_in_process():
    """Reference: each set run alone in this process (the unbatched path); compared: batches of 2
    sets (one batched simulation per loop) as the pool's unit of work. The batched arms repeat the
    single arms' arithmetic, so the outcomes are equal bit for bit (within 1e-12 asserted first)."""
    nominal = assist_arm()
    study = TimeDomainStudy(fixture_design(), tune_pid(nominal), nominal, decimate=10)
    sets = sample_parameter_sets(nominal, 4, seed=5)
    with ThreadPoolExecutor(1) as ex:
        local = run_campaign(study, sets, ex, progress=False)
    pooled = run_batched_campaign(study.batch, sets, max_workers=2, progress=False)
    assert not local.failures and not pooled.failures
    for a, b in zip(local.results, pooled.results, strict=True):
        np.testing.assert_allclose(np.array(b.tracking["preview_hinf"]["all"]),
                                   np.array(a.tracking["preview_hinf"]["all"]), rtol=1e-12, atol=0)
        assert a.tracking == b.tracking and a.step_settling_s == b.step_settling_s
        assert a.step_overshoot_percent == b.step_overshoot_percent
        for method in ("inversion_based", "preview_hinf"):
            np.testing.assert_array_equal(a.tracking_error[method], b.tracking_error[method])
            np.testing.assert_array_equal(a.step_motor_deviation[method], b.step_motor_deviation[method])
    summary = time_domain_summary(local.results)
    for method in ("inversion_based", "preview_hinf"):
        worst = summary[method]["tracking"]["all"]["max_abs_error_worst"]
        assert len(worst) == 2 and all(0 < w < 0.5 for w in worst)  # tracked, not diverged
        assert summary[method]["step_settling_s"]["sets"] == 4


@pytest.mark.slow
def test_studies_over_one_method_each_join_to_the_study_over_both():
    """reproduce runs the inversion-based sets beside the design and the preview sets after it:
    joined per set they are the outcome of one study over both methods, bit for bit (dict order
    and the series' times included)."""
    from diagrams.monte_carlo.studies import join_outcomes

    nominal = assist_arm()
    design, pid = fixture_design(), tune_pid(nominal)
    sets = sample_parameter_sets(nominal, 2, seed=5)
    both = TimeDomainStudy(design, pid, nominal, decimate=10).batch(sets)
    inv = TimeDomainStudy(None, pid, nominal, decimate=10, methods=("inversion_based",)).batch(sets)
    pre = TimeDomainStudy(design, None, nominal, decimate=10, methods=("preview_hinf",)).batch(sets)
    for whole, a, b in zip(both, inv, pre, strict=True):
        joined = join_outcomes([a, b])
        assert list(joined.tracking) == list(whole.tracking) == ["inversion_based", "preview_hinf"]
        assert joined.tracking == whole.tracking and joined.step_settling_s == whole.step_settling_s
        assert joined.step_overshoot_percent == whole.step_overshoot_percent
        np.testing.assert_array_equal(joined.tracking_times, whole.tracking_times)
        np.testing.assert_array_equal(joined.step_times, whole.step_times)
        for method in whole.tracking:
            np.testing.assert_array_equal(joined.tracking_error[method], whole.tracking_error[method])
            np.testing.assert_array_equal(joined.step_motor_deviation[method],
                                          whole.step_motor_deviation[method])
    with pytest.raises(ValueError, match="distinct entries"):
        TimeDomainStudy(design, pid, nominal, methods=("pid",))
