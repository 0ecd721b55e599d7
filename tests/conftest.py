"""Session fixtures shared by the test packages, and how the suite is split over processes.

The suite runs on 2 pytest-xdist workers (``-n 2 --dist loadgroup`` in pyproject.toml): every
test module is one group, run whole by one worker, so that a module's fixtures are computed once;
the sampled-arm modules form one group (their session fixtures, the acceptance arms' campaigns and
designs, are computed once), scheduled first since it is the longest. ``-n 0`` runs everything in
one process, in the same order. The workers (and what they start) run OpenBLAS on one thread.
"""

import os
import sys

import pytest

if os.environ.get("PYTEST_XDIST_WORKER") and "numpy" not in sys.modules:
    # two workers, each with its own subprocesses and pools, on 2 cores: OpenBLAS's threads
    # (2 per process by default, busy-waiting) then took the coupled H_ff tests from 80 s to 463 s
    # in one suite run; every design already runs its BLAS on one thread (design.blas)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

SAMPLED_ARM_GROUP = "sampled_arms"
SAMPLED_ARM_MODULES = frozenset({
    "tests.diagrams.test_sampled_arms_design",
    "tests.diagrams.test_sampled_arm_tracking",
    "tests.diagrams.test_sampled_arms_identification",
})
"""The modules that share the session fixtures of the acceptance arms."""


def _group(item) -> str:
    module = getattr(item, "module", None)
    name = module.__name__ if module is not None else item.nodeid.split("::")[0]
    return SAMPLED_ARM_GROUP if name in SAMPLED_ARM_MODULES else name


def pytest_collection_modifyitems(config, items):
    # one xdist group per module (the sampled-arm modules together), the sampled-arm group first
    for item in items:
        item.add_marker(pytest.mark.xdist_group(_group(item)))
    items.sort(key=lambda item: _group(item) != SAMPLED_ARM_GROUP)


@pytest.fixture(scope="session")
def sampled_arm_runs(tmp_path_factory):
    """The acceptance arms of :mod:`tests.support.sampled_arms` (seed SEED, N_ARMS arms), each taken
    through ``elastic-hinf experiment`` (reduced plan) and ``elastic-hinf identify``, two arms at a
    time; computed once per session (a few minutes) in a temporary directory whose JSON files are
    the artifacts (``run.arm_path``, ``run.model_path``, ...)."""
    from tests.support.sampled_arms import identify_sampled_arms

    return identify_sampled_arms(tmp_path_factory.mktemp("sampled_arms"))


@pytest.fixture(scope="session")
def sampled_arm_designs(sampled_arm_runs):
    """``elastic-hinf design`` of the first acceptance arms (:func:`tests.support.sampled_arms.
    design_arm_count`, default 3), the default structure and spec, two at a time; computed once per
    session and shared by the design acceptance and the sampled-arm tracking test."""
    from tests.support.sampled_arms import design_sampled_arms

    return design_sampled_arms(sampled_arm_runs)
