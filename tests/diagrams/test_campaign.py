"""The campaign runner: order, failures, executors (process pool, threads, Dask LocalCluster)."""

from concurrent.futures import ThreadPoolExecutor

import pytest

from diagrams.campaign import run_campaign
from systems.arm_parameters import assist_arm
from tests.support.campaign_tasks import first_resonance_or_fail, noisy_sum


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


def test_process_pool_equals_in_process_run():
    seeds = list(range(6))
    with ThreadPoolExecutor(1) as ex:
        local = run_campaign(noisy_sum, seeds, ex, progress=False)
    pooled = run_campaign(noisy_sum, seeds, max_workers=2, progress=False)
    assert pooled.results == local.results and not pooled.failures


@pytest.mark.slow
def test_dask_local_cluster_equals_local_run():
    import distributed  # in the dev extra, so CI always runs the Dask path
    seeds = list(range(8))
    with ThreadPoolExecutor(1) as ex:
        local = run_campaign(noisy_sum, seeds, ex, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=None, processes=True) as cluster, \
            distributed.Client(cluster) as client:
        remote = run_campaign(noisy_sum, seeds, client.get_executor(), progress=False)
    assert remote.results == local.results
