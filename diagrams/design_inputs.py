"""Design inputs straight from the Drake model, without an identification experiment.

For development, tests and benchmarks of the H-infinity design (issue 4) when no identified model
(``design.identified_model.IdentifiedModel``) is at hand: G_0 is the linearization of Sigma at the
nominal configuration q = (0, 0); Delta_G,ab(w) = max_i |G_i,ab - G_0,ab| over the seven
configurations' linearizations (Section III-D with exact FRFs); W_Delta,ab is a stable,
minimum-phase rational upper bound of it fitted here; the resonance ranges are the spreads of the
linearizations' lightly damped pole pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from scipy.optimize import least_squares

from design.lti import freqresp, ss_from_zpk
from diagrams.compensated_arm import linearize_compensated_arm
from systems.arm_parameters import ArmParameters, assist_arm, seven_configurations


@dataclass(frozen=True)
class DesignInputs:
    """G0 (continuous n x n), w_delta (n x n continuous SISO tf), resonance_range_hz (modes x 2)."""

    G0: control.StateSpace
    w_delta: list
    resonance_range_hz: np.ndarray
    frequencies_hz: np.ndarray
    delta_g: np.ndarray
    models: list


def _resonances(sys) -> np.ndarray:
    ev = np.linalg.eigvals(sys.A)
    up = ev[(ev.imag > 1e-6) & (-ev.real / np.abs(ev) < 0.5)]
    return np.sort(np.abs(up)) / (2 * np.pi)


def fit_bound(f_hz: np.ndarray, envelope: np.ndarray, n_peaks: int | None = None) -> control.TransferFunction:
    """Stable, minimum-phase, biproper W(s) with |W(j 2 pi f)| >= envelope on the grid.

    Structure k (s + z0)/(s + p0) prod_r [(s^2 + 2 zz_r w_r s + w_r^2)/(s^2 + 2 zp_r w_r s + w_r^2)]
    (s + z2)/(s + p2): a low-frequency step, one resonant peak per local maximum of the envelope,
    a high-frequency step; fitted in log magnitude, then scaled up to bound every grid point.
    """
    f = np.asarray(f_hz, dtype=float)
    env = np.maximum(np.asarray(envelope, dtype=float), 1e-30)
    w = 2 * np.pi * f
    le = np.log(env)
    # local maxima (peaks) above 1 Hz, by prominence
    idx = [k for k in range(1, len(f) - 1) if le[k] >= le[k - 1] and le[k] >= le[k + 1] and f[k] > 1.0]
    idx = sorted(idx, key=lambda k: -(le[k] - np.min(le[max(0, k - 40) : k + 1])))
    idx = sorted(idx[: (2 if n_peaks is None else n_peaks)])
    wr0 = w[idx]

    def model(p):
        k, z0, p0, z2, p2 = np.exp(p[:5])
        s = 1j * w
        h = k * (s + z0) / (s + p0) * (s + z2) / (s + p2)
        for r in range(len(idx)):
            wr, zz, zp = np.exp(p[5 + 3 * r : 8 + 3 * r])
            h = h * (s**2 + 2 * zz * wr * s + wr**2) / (s**2 + 2 * zp * wr * s + wr**2)
        return h

    def resid(p):
        r = np.log(np.abs(model(p))) - le
        return np.where(r < 0, 3.0 * r, r)

    p0 = [np.log(env[-1]), np.log(w[0] * 10), np.log(w[0]), np.log(w[-1] / 3), np.log(w[len(w) // 2])]
    for wr in wr0:
        p0 += [np.log(wr), np.log(0.3), np.log(0.03)]
    lw, hw = np.log(w[0] / 10), np.log(w[-1] * 10)
    lb = [-np.inf, lw, lw, lw, lw] + [lw, np.log(1e-3), np.log(1e-3)] * len(idx)
    ub = [np.inf, hw, hw, hw, hw] + [hw, np.log(2.0), np.log(2.0)] * len(idx)
    p0 = np.clip(p0, np.array(lb) + 1e-9, np.array(ub) - 1e-9)
    sol = least_squares(resid, p0, bounds=(lb, ub), method="trf")
    p = sol.x
    scale = float(np.max(env / np.abs(model(p))))
    k, z0, p0_, z2, p2 = np.exp(p[:5])
    zeros = [-z0, -z2]
    poles = [-p0_, -p2]
    for r in range(len(idx)):
        wr, zz, zp = np.exp(p[5 + 3 * r : 8 + 3 * r])
        zeros += list(np.roots([1, 2 * zz * wr, wr**2]))
        poles += list(np.roots([1, 2 * zp * wr, wr**2]))
    return control.tf(ss_from_zpk(zeros, poles, k * scale * 1.0001))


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
    cfgs = seven_configurations() if configurations is None else np.asarray(configurations, dtype=float)
    arms = [arm] * len(cfgs) if arms is None else list(arms)
    if len(arms) != len(cfgs):
        raise ValueError(f"arms has {len(arms)} entries for {len(cfgs)} configurations")
    models = [linearize_compensated_arm(a, q, estimate=arm) for a, q in zip(arms, cfgs, strict=True)]
    G0 = models[0]
    f = np.logspace(np.log10(f_min_hz), np.log10(f_max_hz), n_freq)
    res = np.array([_resonances(m) for m in models])
    f = np.unique(np.concatenate([f, res.ravel()]))
    w = 2 * np.pi * f
    r0 = freqresp(G0, w)
    dg = (
        np.max([np.abs(freqresp(m, w) - r0) for m in models[1:]], axis=0)
        if len(models) > 1
        else np.zeros_like(r0.real)
    )
    n = G0.ninputs
    wd = [[fit_bound(f, np.maximum(dg[a, b], 1e-3 * np.abs(r0[a, b]))) for b in range(n)] for a in range(n)]
    rr = np.stack([res.min(axis=0), res.max(axis=0)], axis=1)
    return DesignInputs(
        G0=G0,
        w_delta=wd,
        resonance_range_hz=rr,
        frequencies_hz=f,
        delta_g=np.moveaxis(dg, 2, 0),
        models=models,
    )


def exact_identified_model(arm: ArmParameters | None = None, ts: float = 0.004):
    """An ``IdentifiedModel`` built from exact linearizations (no experiment, sigma = 0).

    For running ``elastic-hinf design`` and its tests without an identification campaign: the FRFs
    are the seven configurations' exact G_i(j w) on the grid of :func:`model_design_inputs`, the
    fitted parameters are the arm's own, W_Delta and the resonance ranges as there.
    """
    from design.identified_model import IdentifiedModel

    arm = assist_arm() if arm is None else arm
    di = model_design_inputs(arm)
    cfgs = seven_configurations()
    w = 2 * np.pi * di.frequencies_hz
    frf = np.stack([np.moveaxis(freqresp(m, w), 2, 0) for m in di.models])
    n = di.G0.ninputs
    params = np.array([[arm.stiffness, arm.link_friction, arm.motor_friction]] * len(cfgs), dtype=float)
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
        delta_g=di.delta_g,
        G0=di.G0,
        w_delta=wd,
        resonance_range_hz=di.resonance_range_hz,
        configuration_parameters=params,
        configuration_standard_errors=np.zeros(params.shape),
        metadata={"source": "exact linearizations"},
    )


def identified_design_inputs(model, rigid: ArmParameters, n_freq: int = 400) -> DesignInputs:
    """Design inputs from an identified model's *parametric* per-configuration fits.

    G_0 is the identified nominal model; Delta_G is the spread max_i |G_i - G_0| of the grey-box
    models fitted at each configuration (``model.configuration_parameters``: K, F_v, F_vm per
    configuration, with the rigid model ``rigid`` held fixed), evaluated on a dense grid from
    0.05 to 100 Hz, and W_Delta its bound (:func:`fit_bound`). Unlike the FRF-based Delta_G of
    Section III-D, this spread carries no FRF noise and extends beyond the excited band (the
    paper allows Delta_G to "include model variations due to uncertain parameters"); see
    docs/design.md for why the reproduction designs with it.
    """
    nominal = rigid.replace(stiffness=tuple(model.stiffness), link_friction=tuple(model.link_friction),
                            motor_friction=tuple(model.motor_friction))
    arms = [rigid.replace(stiffness=tuple(p[0]), link_friction=tuple(p[1]), motor_friction=tuple(p[2]))
            for p in np.asarray(model.configuration_parameters, dtype=float)]
    return model_design_inputs(nominal, model.configurations, n_freq=n_freq, arms=arms)
