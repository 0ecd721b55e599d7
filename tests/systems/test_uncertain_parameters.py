"""The Section V-A sampler: ranges, determinism, validation."""

import numpy as np
import pytest

from systems.arm_parameters import assist_arm
from systems.uncertain_parameters import (
    FLEXIBLE_FIELDS,
    RIGID_FIELDS,
    UncertaintyRanges,
    sample_parameter_set,
    sample_parameter_sets,
)


def test_sets_stay_within_the_papers_ranges_and_fill_them():
    nom = assist_arm()
    sets = sample_parameter_sets(nom, 400, seed=7)
    for fields, half in ((RIGID_FIELDS, 0.10), (FLEXIBLE_FIELDS, 0.30)):
        for f in fields:
            ratio = np.array([getattr(s, f) for s in sets]) / np.asarray(getattr(nom, f))
            assert ratio.min() >= 1 - half and ratio.max() <= 1 + half
            # 400 uniform draws: the extreme 2 % of each side is reached with probability > 0.9996
            assert ratio.min() < 1 - 0.96 * half and ratio.max() > 1 + 0.96 * half
    payload = np.array([s.payload for s in sets])
    assert payload.min() >= 0.0 and payload.max() <= 3.0 and payload.max() > 2.9
    for s in sets:
        assert s.link_lengths == nom.link_lengths and s.gravity == nom.gravity


def test_set_k_depends_only_on_seed_and_k():
    nom = assist_arm()
    all_sets = sample_parameter_sets(nom, 10, seed=3)
    assert [sample_parameter_set(nom, 3, k) for k in reversed(range(10))][::-1] == all_sets
    assert sample_parameter_sets(nom, 10, seed=4) != all_sets


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="rigid must be in"):
        UncertaintyRanges(rigid=1.5)
    with pytest.raises(ValueError, match="payload_kg"):
        UncertaintyRanges(payload_kg=(2.0, 1.0))
    with pytest.raises(ValueError, match="count must be an integer >= 1, got 0"):
        sample_parameter_sets(assist_arm(), 0, seed=1)
    # refused, not truncated
    for kwargs, match in [({"count": 2.7, "seed": 1}, "count must be an integer >= 1, got 2.7"),
                          ({"count": True, "seed": 1}, "count must be an integer >= 1, got True"),
                          ({"count": 2, "seed": 1.9}, "seed must be an integer >= 0, got 1.9"),
                          ({"count": 2, "seed": -1}, "seed must be an integer >= 0, got -1")]:
        with pytest.raises(ValueError, match=match):
            sample_parameter_sets(assist_arm(), **kwargs)


def test_default_ranges_are_the_papers():
    from design import paper  # the one home of the paper's numbers (Section V-A)

    r = UncertaintyRanges()
    assert (r.rigid, r.flexible, r.payload_kg) == (paper.UNCERTAINTY["rigid"], paper.UNCERTAINTY["flexible"],
                                                   paper.UNCERTAINTY["payload_kg"])
