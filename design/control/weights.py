"""Frequency weights of the H-infinity design, eqs (22)-(27), and the per-joint design configuration.

Every weight is a continuous SISO ``control.StateSpace`` (balanced, never a companion form: the
Riccati solvers of the synthesis break on badly scaled realizations). Frequencies are in rad/s
unless a name ends in ``_hz``.

Symbols (the paper's, Section IV-A):

- W_notch (24)-(25): a peak of height 1/eps_max centred on sqrt(w0_min w0_max), the spread of the
  first resonance over the configurations; in W1 it forces a small |S_y| there (damped modes).
- W1_fb = k1 W_notch W_I (22), with the low-frequency factor W_I = (s + w_I)/(s + eps_I w_I) that
  this implementation adds (see ``low_frequency_factor``; without it the controller has no
  integral action).
- W2_fb = k2 W_Delta (22): the additive uncertainty bound, made biproper (D12 full rank).
- W3_fb = 1 / (W13 W1_fb), 1/W13 = k13 (K13 s + w_c13 eps13)/(s + w_c13) (23).
- W1_ff = k1_ff W_notch W10 and W2_ff = k2_ff W_Delta, 1/W10 = ((sqrt(K10) s + w_c1 sqrt(eps10))
  / (s + w_c1))^2 (26)-(27).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace

import control
import numpy as np

from design import paper
from design.analysis.lti import balanced_ss, ss_from_zpk
from design.json_file import read_json
from design.sample_time import check_period


def _positive(name: str, value, upper: float | None = None, strict_upper: bool = True) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as err:
        raise TypeError(f"{name} must be a number, got {value!r}") from err
    if not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    if upper is not None and (v >= upper if strict_upper else v > upper):
        raise ValueError(f"{name} must be < {upper}, got {value!r}")
    return v


def notch_weight(w0_min: float, w0_max: float, eps_max: float, eps_bar: float) -> control.StateSpace:
    """W_notch of eqs (24)-(25).

    W_notch(s) = (s^2 + alpha s + w0_min w0_max) / (s^2 + eps_max alpha s + w0_min w0_max),
    alpha = (w0_max - w0_min)/eps_bar sqrt((1 - eps_bar^2)/(1 - eps_max^2)).

    Parameters
    ----------
    w0_min, w0_max : float
        Lowest and highest resonance frequency over the configurations, rad/s (0 < min < max).
    eps_max : float
        1/eps_max is the peak gain at sqrt(w0_min w0_max); 0 < eps_max < eps_bar.
    eps_bar : float
        Sets the peak width alpha of (25); eps_max < eps_bar < 1.

    Returns
    -------
    control.StateSpace
        Stable, minimum phase, biproper, unit gain at 0 and infinity.
    """
    w0_min = _positive("w0_min", w0_min)
    w0_max = _positive("w0_max", w0_max)
    if w0_max <= w0_min:
        raise ValueError(f"W_notch: w0_max ({w0_max}) must exceed w0_min ({w0_min}) rad/s")
    eps_bar = _positive("W_notch eps_bar", eps_bar, upper=1.0)
    eps_max = _positive("W_notch eps_max", eps_max, upper=eps_bar)
    alpha = (w0_max - w0_min) / eps_bar * math.sqrt((1 - eps_bar**2) / (1 - eps_max**2))
    w2 = w0_min * w0_max
    return balanced_ss(control.tf([1.0, alpha, w2], [1.0, eps_max * alpha, w2]))


def low_frequency_factor(w_i: float, eps_i: float) -> control.StateSpace:
    """W_I(s) = (s + w_I)/(s + eps_I w_I): gain 1/eps_I below eps_I w_I, 1 above w_I (rad/s).

    Multiplied into W1 (and divided out of W3 through W3 = 1/(W13 W1)), it makes the optimal
    controller carry a pole at -eps_I w_I that the design then isolates as an exact integrator.
    """
    w_i = _positive("W_I w_i", w_i)
    eps_i = _positive("W_I eps_i", eps_i, upper=1.0)
    return balanced_ss(control.tf([1.0, w_i], [1.0, eps_i * w_i]))


def w13_inverse(k13: float, big_k: float, w_c13: float, eps13: float) -> control.StateSpace:
    """1/W13 = k13 (K s + w_c13 eps)/(s + w_c13) of eq (23): k13 eps at DC, k13 K at infinity."""
    k13 = _positive("W13 k13", k13)
    big_k = _positive("W13 K", big_k)
    w_c13 = _positive("W13 w_c13", w_c13)
    eps13 = _positive("W13 eps", eps13)
    return balanced_ss(control.tf([k13 * big_k, k13 * w_c13 * eps13], [1.0, w_c13]))


def w10_inverse(big_k: float, w_c1: float, eps10: float) -> control.StateSpace:
    """1/W10 = ((sqrt(K) s + w_c1 sqrt(eps))/(s + w_c1))^2 of eq (27): eps at DC, K at infinity."""
    big_k = _positive("W10 K", big_k)
    w_c1 = _positive("W10 w_c1", w_c1)
    eps10 = _positive("W10 eps", eps10)
    z = w_c1 * math.sqrt(eps10) / math.sqrt(big_k)
    return ss_from_zpk([-z, -z], [-w_c1, -w_c1], big_k)


def biproper_bound(w_delta, corner: float) -> control.StateSpace:
    """A biproper upper bound of W_Delta: W_Delta (1 + s/corner)^r, r its relative degree.

    |1 + j w/corner| >= 1, so the result still bounds |Delta_G|; its nonzero feedthrough keeps
    D12 of the four-block problem full rank (a strictly proper W2 makes ``hinfsyn`` hang).

    Parameters
    ----------
    w_delta : control.LTI
        Stable continuous SISO uncertainty bound.
    corner : float
        Corner frequency of the added zeros, rad/s.
    """
    corner = _positive("W_Delta corner", corner)
    tf = control.tf(w_delta)
    if not tf.issiso() or tf.isdtime(strict=True):
        raise ValueError("W_Delta must be a continuous SISO system")
    num = np.trim_zeros(np.atleast_1d(np.squeeze(tf.num[0][0])), "f")
    den = np.trim_zeros(np.atleast_1d(np.squeeze(tf.den[0][0])), "f")
    if num.size == 0:
        raise ValueError("W_Delta is identically zero")
    poles = np.roots(den)
    if np.any(poles.real >= 0):
        raise ValueError(f"W_Delta must be stable, has poles {poles[poles.real >= 0]}")
    rel = den.size - num.size
    if rel < 0:
        raise ValueError("W_Delta must be proper")
    zeros = list(np.roots(num)) + [-corner] * rel
    gain = num[0] / den[0] / corner**rel
    return ss_from_zpk(zeros, list(poles), gain)


@dataclass(frozen=True)
class JointDesignConfig:
    """Weights and orders of one joint's design (field defaults = joint 1's, docs/design.md).

    Attributes (rad/s unless ``_hz``)
    ----------
    k1, k2, k13 : float
        Gains of W1_fb, W2_fb and 1/W13 (eqs (22)-(23)).
    eps_max, eps_bar : float
        W_notch depth and width (24)-(25).
    notch_resonance : int
        Which resonance range of the identified model centres W_notch (0 = first).
    notch_widen : float
        The range [f_min, f_max] is widened to [f_min/notch_widen, f_max*notch_widen].
    w_i_hz, eps_i : float
        Low-frequency factor W_I of W1 (corner, Hz, and low-frequency depth).
    big_k13, w_c13_hz, eps13 : float
        K, w_c13 (Hz) and eps of 1/W13 (23).
    k1_ff, k2_ff : float
        Gains of W1_ff and W2_ff (26)-(27).
    big_k10, w_c1_hz, eps10 : float
        K, w_c1 (Hz) and eps of 1/W10 (27).
    w_delta_corner_hz : float
        Corner of the zeros that make W_Delta biproper.
    effort_hf : float
        Gain of a high-pass term k_hf s / (s + w_hf) added to W2_ff (>= 0; 0 disables), per
        rad/s^2 of u. W_Delta alone falls with |G| above the band, so W2_ff = k2_ff W_Delta barely
        penalizes effort there: H_ff then inverts G up to s -> infinity, which Tustin maps onto the
        Nyquist frequency (|H_ff| reached 5e6 at 125 Hz and sigma_max(S2), sigma_max(T2) 20 dB
        there). The default 1e-5 caps it without touching the 0.2-2 Hz errors (docs/design.md).
    effort_hf_corner_hz : float
        w_hf / (2 pi), Hz (> 0): above the band the references occupy (default 60 Hz).
    integrator_shift : float
        eps of the integrator shift 1/s -> 1/(s + eps) used for the feedback synthesis, rad/s.
        Must exceed the W_I pole eps_i w_I (otherwise the isolated loop has a slow unstable pole).
    feedforward_shift : float
        The same shift in the feedforward plant of Fig. 6 (rad/s, >= 0). 0 keeps the exact
        integrator: the feedforward inverts G~_0i, and any shift eps costs an error ~ eps/w in
        the low-frequency match.
    feedforward_delay_samples : float
        Input delay (samples, >= 0, first-order Pade) added to G~_0i in the feedforward plant to
        model the zero-order hold (0.5 = its mean delay Ts/2).
    feedback_order, feedforward_order : int
        Orders of the reduced H_fb (integrator included) and H_ff.
    gamma_tolerance : float
        Relative width of the final gamma bisection bracket.
    """

    k1: float = 0.3
    k2: float = 1.0
    k13: float = 0.3
    eps_max: float = 0.1
    eps_bar: float = 0.5
    notch_resonance: int = 0
    notch_widen: float = 1.0
    w_i_hz: float = 20.0
    eps_i: float = 1e-5
    big_k13: float = 2.0
    w_c13_hz: float = 20.0
    eps13: float = 1e-3
    k1_ff: float = 1.0
    k2_ff: float = 1.0
    big_k10: float = 2.0
    w_c1_hz: float = 100.0
    eps10: float = 1e-4
    w_delta_corner_hz: float = 200.0
    effort_hf: float = 1e-5
    effort_hf_corner_hz: float = 60.0
    integrator_shift: float = 0.01
    feedforward_shift: float = 0.0
    feedforward_delay_samples: float = 0.5
    feedback_order: int = 8
    feedforward_order: int = 16
    gamma_tolerance: float = 0.01

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.type == "int" or f.name in ("notch_resonance", "feedback_order", "feedforward_order"):
                if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                    raise TypeError(f"JointDesignConfig.{f.name} must be an int, got {v!r}")
            elif f.name in ("feedforward_shift", "feedforward_delay_samples", "effort_hf"):
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                    raise ValueError(f"JointDesignConfig.{f.name} must be finite and >= 0, got {v!r}")
            else:
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                    raise ValueError(f"JointDesignConfig.{f.name} must be a finite number > 0, got {v!r}")
        if self.notch_resonance < 0:
            raise ValueError(f"JointDesignConfig.notch_resonance must be >= 0, got {self.notch_resonance}")
        if self.feedback_order < 2:
            raise ValueError(f"JointDesignConfig.feedback_order must be >= 2, got {self.feedback_order}")
        if self.feedforward_order < 1:
            raise ValueError(
                f"JointDesignConfig.feedforward_order must be >= 1, got {self.feedforward_order}"
            )
        if not self.w_i_pole < self.integrator_shift:
            raise ValueError(
                f"JointDesignConfig: the W_I pole eps_i w_I = {self.w_i_pole:.4g} rad/s must lie below "
                f"integrator_shift = {self.integrator_shift:.4g} rad/s (else the isolated loop has a slow "
                "unstable pole); lower eps_i or raise integrator_shift"
            )
        if self.notch_widen < 1:
            raise ValueError(f"JointDesignConfig.notch_widen must be >= 1, got {self.notch_widen}")

    @property
    def w_i_pole(self) -> float:
        """eps_I w_I, rad/s: the pole of W_I that the optimal H_fb copies and the design isolates
        as the exact integrator; below ``integrator_shift``."""
        return self.eps_i * 2 * math.pi * self.w_i_hz


def _default_joints() -> tuple:
    return default_config(2).joints


@dataclass(frozen=True)
class DesignConfig:
    """Design configuration: one ``JointDesignConfig`` per joint and the sample time Ts (s)."""

    joints: tuple = field(default_factory=_default_joints)
    sample_time: float = paper.SAMPLE_TIME

    def __post_init__(self):
        object.__setattr__(self, "joints", tuple(self.joints))
        if not self.joints or not all(isinstance(j, JointDesignConfig) for j in self.joints):
            raise TypeError("DesignConfig.joints must be a non-empty sequence of JointDesignConfig")
        object.__setattr__(self, "sample_time", check_period("DesignConfig.sample_time", self.sample_time))

    def to_dict(self) -> dict:
        """JSON-compatible dict (the ``--config`` file format)."""
        return {"sample_time": self.sample_time, "joints": [asdict(j) for j in self.joints]}

    @classmethod
    def from_dict(cls, d: dict, n: int = 2, base: DesignConfig | None = None) -> DesignConfig:
        """Overrides on top of ``base`` (defaults): ``{"sample_time": .., "joints": [{..}, ..],
        "all_joints": {..}}``; ``all_joints`` applies to every joint before the per-joint entries.
        Unknown keys raise ``ValueError`` naming them."""
        base = default_config(n) if base is None else base
        if not isinstance(d, dict):
            raise TypeError(f"design config must be a JSON object, got {type(d).__name__}")
        unknown = set(d) - {"sample_time", "joints", "all_joints"}
        if unknown:
            raise ValueError(f"design config: unknown keys {sorted(unknown)}")
        names = {f.name for f in fields(JointDesignConfig)}
        joints = list(base.joints)
        common = d.get("all_joints", {})
        per = d.get("joints", [{}] * len(joints))
        if not isinstance(per, list) or len(per) != len(joints):
            raise ValueError(f"design config: 'joints' must be a list of {len(joints)} objects")
        for i in range(len(joints)):
            for src in (common, per[i]):
                if not isinstance(src, dict):
                    raise TypeError(f"design config: joint {i} overrides must be an object")
                bad = set(src) - names
                if bad:
                    raise ValueError(f"design config: joint {i}: unknown weight parameters {sorted(bad)}")
                joints[i] = replace(joints[i], **src)
        return cls(joints=tuple(joints), sample_time=d.get("sample_time", base.sample_time))

    @classmethod
    def load(cls, path, n: int = 2) -> DesignConfig:
        """Read a ``--config`` JSON file (overrides of the defaults)."""
        return cls.from_dict(read_json(path), n=n)


JOINT_1_DEFAULTS = dict(
    k1=0.3,
    k2=1.0,
    k13=0.3,
    w_i_hz=22.0,
    eps_i=2.5e-3,
    eps_max=0.2,
    eps_bar=0.5,
    integrator_shift=2.0,
    k1_ff=0.5,
    big_k10=2.0,
    w_c1_hz=100.0,
    eps10=1e-5,
    effort_hf=1e-5,
    feedforward_order=16,
)
"""Default weights of joint 1 (shoulder), chosen on the default arm (docs/design.md)."""

JOINT_2_DEFAULTS = dict(
    k1=0.6,
    k2=0.5,
    k13=1.0,
    w_i_hz=22.0,
    eps_i=1e-3,
    eps_max=0.4,
    eps_bar=0.97,
    integrator_shift=1.5,
    k1_ff=3.0,
    big_k10=2.0,
    w_c1_hz=100.0,
    eps10=1e-4,
    effort_hf=3e-6,
    feedforward_order=24,
)
"""Default weights of joint 2 (elbow); its second resonance (20-28 Hz) sits at the crossover."""


def default_config(n: int = 2) -> DesignConfig:
    """The documented defaults (docs/design.md) for an n-joint arm; joints beyond 2 copy joint 2."""
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    j1 = JointDesignConfig(**JOINT_1_DEFAULTS)
    j2 = JointDesignConfig(**JOINT_2_DEFAULTS)
    joints = (j1, j2) + (j2,) * max(0, n - 2)
    return DesignConfig(joints=joints[:n])


@dataclass(frozen=True)
class FeedbackWeights:
    """W1_fb, W2_fb, W3_fb of eqs (22)-(23) (continuous SISO state space)."""

    w1: control.StateSpace
    w2: control.StateSpace
    w3: control.StateSpace
    notch: control.StateSpace
    w_delta: control.StateSpace


@dataclass(frozen=True)
class FeedforwardWeights:
    """W1_ff, W2_ff of eqs (26)-(27)."""

    w1: control.StateSpace
    w2: control.StateSpace


def feedback_weights(cfg: JointDesignConfig, w_delta, resonance_hz) -> FeedbackWeights:
    """Eqs (22)-(23) with the low-frequency factor: W1 = k1 W_notch W_I, W2 = k2 W_Delta,
    W3 = 1/(W13 W1).

    Parameters
    ----------
    cfg : JointDesignConfig
    w_delta : control.LTI
        The joint's uncertainty bound W_Delta,ii (made biproper here).
    resonance_hz : (float, float)
        (f_min, f_max) of the resonance the notch covers, Hz.
    """
    f_min, f_max = (float(v) for v in resonance_hz)
    f_min, f_max = f_min / cfg.notch_widen, f_max * cfg.notch_widen
    if not (0 < f_min < f_max):
        raise ValueError(f"resonance range must be 0 < f_min < f_max Hz, got ({f_min}, {f_max})")
    notch = notch_weight(2 * np.pi * f_min, 2 * np.pi * f_max, cfg.eps_max, cfg.eps_bar)
    wi = low_frequency_factor(2 * np.pi * cfg.w_i_hz, cfg.eps_i)
    w1 = balanced_ss(cfg.k1 * notch * wi)
    wd = biproper_bound(w_delta, 2 * np.pi * cfg.w_delta_corner_hz)
    w2 = balanced_ss(cfg.k2 * wd)
    inv_w1 = balanced_ss(control.ss(_inverse(notch)) * _inverse(wi) * (1.0 / cfg.k1))
    w3 = balanced_ss(w13_inverse(cfg.k13, cfg.big_k13, 2 * np.pi * cfg.w_c13_hz, cfg.eps13) * inv_w1)
    return FeedbackWeights(w1=w1, w2=w2, w3=w3, notch=notch, w_delta=wd)


def feedforward_weights(cfg: JointDesignConfig, w_delta, notch) -> FeedforwardWeights:
    """Eqs (26)-(27): W1_ff = k1_ff W_notch W10, W2_ff = k2_ff W_Delta (biproper) + the
    high-frequency effort term k_hf s / (s + w_hf) (``JointDesignConfig.effort_hf``)."""
    w10 = _inverse(w10_inverse(cfg.big_k10, 2 * np.pi * cfg.w_c1_hz, cfg.eps10))
    w1 = balanced_ss(cfg.k1_ff * notch * w10)
    w2 = cfg.k2_ff * biproper_bound(w_delta, 2 * np.pi * cfg.w_delta_corner_hz)
    if cfg.effort_hf > 0:
        w_hf = 2 * np.pi * cfg.effort_hf_corner_hz
        w2 = control.parallel(w2, control.ss(control.tf([cfg.effort_hf, 0.0], [1.0, w_hf])))
    return FeedforwardWeights(w1=w1, w2=balanced_ss(w2))


def _inverse(sys: control.StateSpace) -> control.StateSpace:
    """Inverse of a biproper SISO system: (A - B D^-1 C, B D^-1, -D^-1 C, D^-1)."""
    d = float(sys.D[0, 0])
    if d == 0:
        raise ValueError("cannot invert a strictly proper weight")
    a = sys.A - sys.B @ sys.C / d
    return balanced_ss(control.ss(a, sys.B / d, -sys.C / d, 1.0 / d))
