"""The campaign runner: order, failures, executors (process pool, threads, Dask LocalCluster)."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from diagrams.campaign import batches, run_batched_campaign, run_campaign
from diagrams.monte_carlo.sensitivity import SensitivityStudy
from diagrams.pid_tuning import tune_pid
from systems.arm_parameters import assist_arm
from systems.uncertain_parameters import sample_parameter_sets
from tests.support.campaign_tasks import first_resonance_or_fail, first_resonances_or_fail, noisy_sum
from tests.support.fixture_design import fixture_design


def test_a_failing_set_does_not_abort_the_campaign():
    arm = assist_arm()
    items = [arm, arm.replace(stiffness=(50.0, 645.0)), arm.with_payload(1.0)]
    with ThreadPoolExecutor(2) as ex:
        out = run_campaign(first_resonance_or_fail, items, ex, progress=False)
    assert len(out.failures) == 1 and out.failures[0].index == 1
    assert "refusing a soft arm" in out.failures[0].error and "stiffness=(50.0" in out.failures[0].item
    assert out.results[1] is None
    assert out.results[0] == pytest.approx(5.72, abs=0.01) and out.results[2] < out.results[0]
    assert out.summary() == "2 of 3 succeeded, 1 failed"


def test_a_batched_campaign_reports_each_failed_item_and_each_item_of_a_failed_batch():
    arm = assist_arm()
    items = [arm.with_payload(1.0), arm.replace(stiffness=(50.0, 645.0)), arm.with_payload(9.0), arm]
    assert batches(len(items), 2) == [range(0, 2), range(2, 4)]
    with ThreadPoolExecutor(1) as ex:
        out = run_batched_campaign(first_resonances_or_fail, items, ex, batch_size=2, progress=False)
    assert out.results[0] == first_resonance_or_fail(items[0])
    assert [f.index for f in out.failures] == [1, 2, 3] and out.results[1:] == [None] * 3
    assert out.failures[0].error == "RuntimeError: refusing a soft arm, K = (50.0, 645.0)"
    assert "stiffness=(50.0" in out.failures[0].item
    assert all(f.error == "ValueError: refusing a batch with a 9.0 kg payload" for f in out.failures[1:])
    assert out.summary() == "1 of 4 succeeded, 3 failed"
    assert batches(7, 2) == [range(0, 2), range(2, 4), range(4, 5), range(5, 7)]
    with pytest.raises(ValueError, match="batch_size must be an integer >= 1"):
        batches(3, 0)


def test_process_pool_equals_in_process_run():
    seeds = list(range(6))
    with ThreadPoolExecutor(1) as ex:
        local = run_campaign(noisy_sum, seeds, ex, progress=False)
    pooled = run_campaign(noisy_sum, seeds, max_workers=2, progress=False)
    assert pooled.results == local.results and not pooled.failures


@pytest.mark.slow
def test_dask_local_cluster_equals_local_run_bit_for_bit():
    """The Table II campaign (eqs (28)-(31) per set) on a Dask LocalCluster over loopback."""
    import distributed  # in the dev extra, so CI always runs the Dask path

    nominal = assist_arm()
    study = SensitivityStudy(fixture_design(), tune_pid(nominal), nominal, omega=np.logspace(-1, 2.8, 300))
    sets = sample_parameter_sets(nominal, 4, seed=9)
    with ThreadPoolExecutor(1) as ex:
        local = run_campaign(study.evaluate, sets, ex, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=None, processes=True) as cluster, \
            distributed.Client(cluster) as client:
        remote = run_campaign(study.evaluate, sets, client.get_executor(), progress=False)
    assert not local.failures and not remote.failures
    for a, b in zip(local.results, remote.results, strict=True):
        for name in ("sigma_s1", "sigma_t1", "sigma_s2", "sigma_t2"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
