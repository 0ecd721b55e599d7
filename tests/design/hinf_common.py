"""Shared, cached inputs for the H-infinity design tests (issue 4): the Drake model's G_0,
W_Delta and resonance ranges (diagrams.design_inputs) and the default design."""

from functools import lru_cache


@lru_cache(maxsize=1)
def inputs():
    from diagrams.design_inputs import model_design_inputs

    return model_design_inputs()


@lru_cache(maxsize=1)
def default_design():
    from design.control.pipeline import design_controllers

    di = inputs()
    return design_controllers(di.G0, di.w_delta, di.resonance_range_hz)


@lru_cache(maxsize=1)
def coupled_design():
    """The default design with the coupled n x n H_ff (design.control.coupled_preview) in place of
    the per-joint ones, on the same H_fb and weights."""
    from dataclasses import replace

    from design.control.coupled_preview import design_coupled_feedforward

    d = default_design()
    return replace(d, coupled=design_coupled_feedforward(inputs().G0, d.joints, d.sample_time,
                                                         d.anticipation_samples))


def pickled_map(fn, items):
    """A ``parallel_map`` (design.mapping) that sends every item through multiprocessing's
    pickler, as a worker process gets it, and runs them last to first."""
    import pickle
    from multiprocessing.reduction import ForkingPickler

    import diagrams.parallel  # noqa: F401 - registers the StateSpace reducer

    copies = [pickle.loads(ForkingPickler.dumps(item)) for item in items]
    return [fn(c) for c in copies[::-1]][::-1]
