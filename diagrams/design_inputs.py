"""Design inputs from Drake linearizations: the parametric spread and its bound W_Delta.

G_0 is the linearization of Sigma (eq (5)) at the nominal configuration; Delta_G,ab(w) =
max_i |G_i,ab - G_0,ab| over the configurations' linearizations (Section III-D with exact
models); W_Delta,ab its stable, minimum-phase bound
(:func:`design.identification.uncertainty.spread_bound`); the
resonance ranges are the spreads of the linearizations' lightly damped pole pairs.

:func:`parametric_design_inputs` is the one implementation of the identified W_Delta's parametric
part: the linearizations of the grey-box models fitted per configuration (eqs (15)-(16)) with the
rigid model held fixed. ``elastic-hinf identify`` calls it (and writes the result into the
identified model); :func:`model_design_inputs` with the true arm serves development, tests and
benchmarks when no identified model is at hand.

:func:`spread_models` builds the corner models of the spec's spread item
(:func:`design.analysis.spread.spread_corners`): Sigma linearized at the nominal configuration
for the arm with a heavier tip payload and its flexible parameters scaled, under the compensator
of the arm as it is.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from design import paper
from design.analysis.lti import freqresp
from design.analysis.modal import elastic_modes_hz
from design.analysis.spread import spread_corners
from design.identification.uncertainty import spread_bound
from diagrams.identification.model import elastic_vector, with_flexible
from diagrams.loops.compensated_arm import linearize_compensated_arm
from diagrams.scenario import Scenario
from systems.arm_parameters import ArmParameters, assist_arm


@dataclass(frozen=True)
class DesignInputs:
    """G0 (continuous n x n), w_delta (n x n continuous SISO tf), resonance_range_hz (modes x 2)."""

    G0: control.StateSpace
    w_delta: list
    resonance_range_hz: np.ndarray
    frequencies_hz: np.ndarray
    delta_g: np.ndarray
    models: list


def _linearizations(estimate: ArmParameters, configurations, arms=None) -> list:
    """Sigma linearized at each configuration: arm ``arms[i]`` (default ``estimate``) under the
    compensator of ``estimate`` (eq (4))."""
    arms = [estimate] * len(configurations) if arms is None else list(arms)
    if len(arms) != len(configurations):
        raise ValueError(f"arms has {len(arms)} entries for {len(configurations)} configurations")
    return [linearize_compensated_arm(a, q, estimate=estimate)
            for a, q in zip(arms, configurations, strict=True)]


def _configuration_arms(rigid: ArmParameters, configurations, configuration_parameters) -> list:
    """``rigid`` with each configuration's fitted [K, F_v, F_vm] (shape (n_config, 3, n))."""
    params = np.asarray(configuration_parameters, dtype=float)
    if params.ndim != 3 or params.shape[0] != len(configurations) or params.shape[1] != 3:
        raise ValueError(f"configuration_parameters must have shape ({len(configurations)}, 3, n), "
                         f"got {params.shape}")
    return [with_flexible(rigid, p) for p in params]


def configuration_models(rigid: ArmParameters, configurations, configuration_parameters) -> list:
    """The continuous n x n G_i(s) of each identified configuration: Sigma linearized at q_i with
    ``rigid`` and that configuration's fitted K, F_v, F_vm, under the compensator of the nominal
    (row 0) fit; the models of :func:`parametric_design_inputs`, without fitting W_Delta."""
    cfgs = np.asarray(configurations, dtype=float)
    arms = _configuration_arms(rigid, cfgs, configuration_parameters)
    return _linearizations(arms[0], cfgs, arms)


def spread_arm(arm: ArmParameters, corner) -> ArmParameters:
    """``arm`` at one :class:`~design.analysis.spread.SpreadCorner`: tip payload
    ``corner.payload_kg``, K scaled by ``corner.stiffness_factor``, F_v and F_vm by
    ``corner.friction_factor``."""
    def scaled(values, factor):
        return tuple(float(v) * factor for v in values)

    return arm.replace(payload=corner.payload_kg,
                       stiffness=scaled(arm.stiffness, corner.stiffness_factor),
                       link_friction=scaled(arm.link_friction, corner.friction_factor),
                       motor_friction=scaled(arm.motor_friction, corner.friction_factor))


def spread_models(arm: ArmParameters, spec, configuration=None) -> list:
    """The continuous n x n G(s) of every corner of ``spec``'s spread item, in the order of
    :func:`design.analysis.spread.spread_corners` for the payload ``arm`` carries (empty when the
    item is off): Sigma linearized at
    ``configuration`` (default the scenario's nominal, row 0) for :func:`spread_arm` of ``arm``,
    under the compensator of ``arm`` (eq (4)). ``arm`` is the arm the design's nominal model
    describes: the true arm for :func:`model_design_inputs`, the nominal fit (rigid model with row
    0 of the configuration parameters) for an identified model."""
    q0 = Scenario().configuration_array[0] if configuration is None else np.asarray(configuration, float)
    return [linearize_compensated_arm(spread_arm(arm, c), q0, estimate=arm)
            for c in spread_corners(spec, arm.payload)]


def identified_spread_models(rigid: ArmParameters, configurations, configuration_parameters, spec) -> list:
    """:func:`spread_models` of an identified model: ``rigid`` with the nominal (row 0) fit of
    ``configuration_parameters``, at the nominal configuration (row 0 of ``configurations``), as
    :func:`configuration_models` builds the nominal model."""
    cfgs = np.asarray(configurations, dtype=float)
    nominal = _configuration_arms(rigid, cfgs, configuration_parameters)[0]
    return spread_models(nominal, spec, cfgs[0])


def tracking_payload_model(arm: ArmParameters, spec, configuration=None):
    """The continuous n x n G_p(s) of ``spec``'s cross payload goal
    (:mod:`design.analysis.payload_tracking`), or None when the goal is off: Sigma linearized at
    ``configuration`` (default the scenario's nominal, row 0) for ``arm`` carrying
    ``spec.tracking_payload_kg`` more at its tip, under the compensator of ``arm`` (eq (4)), which
    does not know the payload. ``arm`` is the arm the design's nominal model describes, as for
    :func:`spread_models`."""
    if not spec.has_cross_payload_goal:
        return None
    q0 = Scenario().configuration_array[0] if configuration is None else np.asarray(configuration, float)
    heavy = arm.with_payload(arm.payload + float(spec.tracking_payload_kg))
    return linearize_compensated_arm(heavy, q0, estimate=arm)


def identified_tracking_payload_model(rigid: ArmParameters, configurations, configuration_parameters, spec):
    """:func:`tracking_payload_model` of an identified model: ``rigid`` with the nominal (row 0)
    fit of ``configuration_parameters``, at the nominal configuration (row 0 of
    ``configurations``), as :func:`identified_spread_models`."""
    cfgs = np.asarray(configurations, dtype=float)
    nominal = _configuration_arms(rigid, cfgs, configuration_parameters)[0]
    return tracking_payload_model(nominal, spec, cfgs[0])


def model_design_inputs(
    arm: ArmParameters | None = None,
    configurations=None,
    f_min_hz: float = 0.05,
    f_max_hz: float = 100.0,
    n_freq: int = 400,
    arms=None,
) -> DesignInputs:
    """G_0, W_Delta and resonance ranges of the Drake model (see the module docstring).

    ``arms`` (optional, one ArmParameters per configuration) are the true arms linearized at each
    configuration, with ``arm`` as the compensator's estimate; by default ``arm`` everywhere.
    """
    arm = assist_arm() if arm is None else arm
    cfgs = Scenario().configuration_array if configurations is None else np.asarray(configurations, float)
    models = _linearizations(arm, cfgs, arms)
    G0 = models[0]
    f = np.logspace(np.log10(f_min_hz), np.log10(f_max_hz), n_freq)
    res = np.array([elastic_modes_hz(m, m.ninputs) for m in models])
    f = np.unique(np.concatenate([f, res.ravel()]))
    w = 2 * np.pi * f
    r0 = np.moveaxis(freqresp(G0, w), 2, 0)
    dg, wd = spread_bound(f, r0, np.stack([np.moveaxis(freqresp(m, w), 2, 0) for m in models]))
    rr = np.stack([res.min(axis=0), res.max(axis=0)], axis=1)
    return DesignInputs(G0=G0, w_delta=wd, resonance_range_hz=rr, frequencies_hz=f, delta_g=dg, models=models)


def exact_identified_model(arm: ArmParameters | None = None, ts: float = paper.SAMPLE_TIME):
    """An ``IdentifiedModel`` built from exact linearizations (no experiment, sigma = 0).

    For running ``elastic-hinf design`` and its tests without an identification campaign: the FRFs
    are the seven configurations' exact G_i(j w) on the grid of :func:`model_design_inputs`, the
    fitted parameters are the arm's own, W_Delta and the resonance ranges as there. With exact
    FRFs (sigma = 0) the FRF-based Delta_G, its noise-subtracted form and the parametric spread
    coincide, and so do ``w_delta`` and ``w_delta_frf``.
    """
    from design.identification.model import IdentifiedModel

    arm = assist_arm() if arm is None else arm
    di = model_design_inputs(arm)
    cfgs = Scenario().configuration_array
    w = 2 * np.pi * di.frequencies_hz
    frf = np.stack([np.moveaxis(freqresp(m, w), 2, 0) for m in di.models])
    n = di.G0.ninputs
    params = np.array([elastic_vector(arm).reshape(3, -1)] * len(cfgs))
    wd = [[control.tf(di.w_delta[a][b]) for b in range(n)] for a in range(n)]
    return IdentifiedModel(
        sample_time=ts,
        configurations=cfgs,
        stiffness=np.array(arm.stiffness),
        link_friction=np.array(arm.link_friction),
        motor_friction=np.array(arm.motor_friction),
        stiffness_se=np.zeros(n),
        link_friction_se=np.zeros(n),
        motor_friction_se=np.zeros(n),
        frequencies=di.frequencies_hz,
        frf=frf,
        sigma=np.zeros(frf.shape),
        delta_g_frf=di.delta_g,
        w_delta_frf=[list(row) for row in wd],
        G0=di.G0,
        w_delta=wd,
        spread_frequencies=di.frequencies_hz,
        delta_g_spread=di.delta_g,
        delta_g_frf_noise_subtracted=di.delta_g,
        resonance_range_hz=di.resonance_range_hz,
        configuration_parameters=params,
        configuration_standard_errors=np.zeros(params.shape),
        metadata={"source": "exact linearizations",
                  "w_delta_source": "parametric spread (exact linearizations)"},
    )


def parametric_design_inputs(rigid: ArmParameters, configurations, configuration_parameters,
                             n_freq: int = 400) -> DesignInputs:
    """G_0, the parametric spread and its bound W_Delta from grey-box fits per configuration.

    The one implementation of the parametric part of the identified W_Delta (``elastic-hinf
    identify`` calls it). Configuration i's model is Sigma linearized (eq (5)) at q_i with the
    rigid model ``rigid`` and that configuration's fitted K, F_v, F_vm (eqs (15)-(16)); row 0 is
    the nominal fit, so G_0 is the identified nominal model. Delta_par = max_i |G_i - G_0| is
    evaluated on a dense grid from 0.05 to 100 Hz (plus the models' resonances) and bounded by
    :func:`design.identification.uncertainty.spread_bound`. Unlike the FRF-based Delta_G of Section III-D it
    carries no FRF noise and extends beyond the excited band (the paper allows Delta_G to
    "include model variations due to uncertain parameters").

    Parameters
    ----------
    rigid : ArmParameters
        The rigid model held fixed in the fit (its K, F_v, F_vm are replaced).
    configurations : array_like, shape (n_config, n)
        q_i, rad; row 0 nominal.
    configuration_parameters : array_like, shape (n_config, 3, n)
        Fitted [K (N m/rad), F_v, F_vm (N m s/rad)] per configuration.
    n_freq : int
        Points of the logarithmic grid.
    """
    cfgs = np.asarray(configurations, dtype=float)
    arms = _configuration_arms(rigid, cfgs, configuration_parameters)
    return model_design_inputs(arms[0], cfgs, n_freq=n_freq, arms=arms)


def identified_design_inputs(model, rigid: ArmParameters, n_freq: int = 400) -> DesignInputs:
    """:func:`parametric_design_inputs` of an identified model (``model.configuration_parameters``).

    ``model.w_delta`` already holds the design's bound (built from this spread by
    ``elastic-hinf identify``); this recomputes the parametric part, e.g. for an older model file.
    """
    return parametric_design_inputs(rigid, model.configurations, model.configuration_parameters,
                                    n_freq=n_freq)
