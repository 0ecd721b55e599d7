"""Session fixtures shared by the test packages."""

import pytest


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
