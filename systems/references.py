"""Desired link motions q_d(t) with exact time derivatives up to the 4th (Section V-A).

A :class:`LinkMotion` is a constant offset plus a sum of smooth segments:

* :class:`SinusoidSegment`: ``A sin(2 pi f (t - t_0)) W(t)``, with a window W that rises from 0
  to 1 over ``ramp`` seconds after ``t_0``, stays at 1 and falls back to 0 over the last ``ramp``
  seconds of the segment;
* :class:`PointToPointSegment`: ``Delta s((t - t_0) / T)``, a rest-to-rest move of duration T.

Both edges use the degree-9 polynomial step s(x) = x^5 (126 - 420 x + 540 x^2 - 315 x^3 + 70 x^4)
whose 1st to 4th derivatives vanish at x = 0 and x = 1, so q_d is C^4: the inversion-based
feedforward tau_d, which needs d^4 q_d / dt^4 (Section V-A, eqs (1)-(2)), stays continuous.

Everything here is plain float arithmetic without numpy, because a reference is evaluated once per
4 ms sample inside the controllers' callbacks (numpy on 2-vectors costs ~10x per call).
Angles in rad, time in s, frequencies in Hz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

ORDERS = 5
"""Number of derivative orders a motion returns: q, dq, ddq, d3q, d4q."""

# s(x) = sum _STEP[k] x^k for k = 0..9, and its derivatives' coefficient lists.
_STEP = (0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0)


def _derivative_coefficients(coeffs):
    return tuple(k * c for k, c in enumerate(coeffs))[1:]


_STEP_DERIVATIVES = [_STEP]
for _ in range(ORDERS - 1):
    _STEP_DERIVATIVES.append(_derivative_coefficients(_STEP_DERIVATIVES[-1]))
_STEP_DERIVATIVES = tuple(_STEP_DERIVATIVES)


def _horner(coeffs, x: float) -> float:
    acc = 0.0
    for c in reversed(coeffs):
        acc = acc * x + c
    return acc


def smooth_step(x: float) -> tuple[float, ...]:
    """s(x) and its derivatives d^k s / dx^k, k = 1..4 (clamped: 0 below x = 0, 1 above x = 1)."""
    if x <= 0.0:
        return (0.0, 0.0, 0.0, 0.0, 0.0)
    if x >= 1.0:
        return (1.0, 0.0, 0.0, 0.0, 0.0)
    return tuple(_horner(c, x) for c in _STEP_DERIVATIVES)


def _check_vector(name: str, values, n: int | None = None) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in values)
    except TypeError as err:
        raise TypeError(f"{name} must be a sequence of numbers, got {values!r}") from err
    if n is not None and len(out) != n:
        raise ValueError(f"{name} must have {n} entries, got {len(out)}: {values!r}")
    if not out or not all(math.isfinite(v) for v in out):
        raise ValueError(f"{name} must be a non-empty sequence of finite numbers, got {values!r}")
    return out


def _check_scalar(name: str, value, low: float, strict: bool = True) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as err:
        raise TypeError(f"{name} must be a number, got {value!r}") from err
    ok = math.isfinite(v) and (v > low if strict else v >= low)
    if not ok:
        raise ValueError(f"{name} must be finite and {'>' if strict else '>='} {low}, got {value!r}")
    return v


@dataclass(frozen=True)
class SinusoidSegment:
    """Windowed sinusoid ``A sin(2 pi f (t - start)) W(t)`` on [start, start + duration].

    Parameters
    ----------
    amplitudes : tuple of float
        A per joint, rad.
    frequency_hz : float
        f, Hz (> 0).
    start : float
        t_0, s (>= 0).
    duration : float
        Segment length, s (> 0), at least twice ``ramp``.
    ramp : float
        Length of each window edge, s (> 0).
    """

    amplitudes: tuple[float, ...]
    frequency_hz: float
    start: float
    duration: float
    ramp: float

    def __post_init__(self):
        object.__setattr__(self, "amplitudes", _check_vector("amplitudes", self.amplitudes))
        object.__setattr__(self, "frequency_hz", _check_scalar("frequency_hz", self.frequency_hz, 0.0))
        object.__setattr__(self, "start", _check_scalar("start", self.start, 0.0, strict=False))
        object.__setattr__(self, "duration", _check_scalar("duration", self.duration, 0.0))
        object.__setattr__(self, "ramp", _check_scalar("ramp", self.ramp, 0.0))
        if 2.0 * self.ramp > self.duration:
            raise ValueError(
                f"ramp must be at most duration / 2 = {self.duration / 2}, got {self.ramp}"
            )

    @property
    def end(self) -> float:
        """End time of the segment, s."""
        return self.start + self.duration

    def window(self, t: float) -> tuple[float, ...]:
        """W(t) and its time derivatives up to the 4th."""
        if t <= self.start or t >= self.end:
            return (0.0, 0.0, 0.0, 0.0, 0.0)
        r = self.ramp
        if t < self.start + r:
            s = smooth_step((t - self.start) / r)
            return tuple(s[k] / r**k for k in range(ORDERS))
        if t > self.end - r:
            s = smooth_step((self.end - t) / r)
            return tuple((-1.0) ** k * s[k] / r**k for k in range(ORDERS))
        return (1.0, 0.0, 0.0, 0.0, 0.0)

    def add_to(self, t: float, out: list[list[float]]) -> None:
        """Add the segment's q and derivatives (Leibniz rule on sin x W) to ``out[order][joint]``."""
        if t <= self.start or t >= self.end:
            return
        w = self.window(t)
        om = 2.0 * math.pi * self.frequency_hz
        ph = om * (t - self.start)
        s, c = math.sin(ph), math.cos(ph)
        sin_d = (s, om * c, -om * om * s, -(om**3) * c, om**4 * s)
        binom = ((1,), (1, 1), (1, 2, 1), (1, 3, 3, 1), (1, 4, 6, 4, 1))
        for k in range(ORDERS):
            val = 0.0
            for j in range(k + 1):
                val += binom[k][j] * sin_d[j] * w[k - j]
            row = out[k]
            for i, a in enumerate(self.amplitudes):
                row[i] += a * val


@dataclass(frozen=True)
class PointToPointSegment:
    """Rest-to-rest move ``displacement * s((t - start) / duration)`` (held after the move).

    Parameters
    ----------
    displacement : tuple of float
        Total motion per joint, rad.
    start : float
        Start time, s (>= 0).
    duration : float
        Move duration, s (> 0).
    """

    displacement: tuple[float, ...]
    start: float
    duration: float

    def __post_init__(self):
        object.__setattr__(self, "displacement", _check_vector("displacement", self.displacement))
        object.__setattr__(self, "start", _check_scalar("start", self.start, 0.0, strict=False))
        object.__setattr__(self, "duration", _check_scalar("duration", self.duration, 0.0))

    @property
    def amplitudes(self) -> tuple[float, ...]:
        return self.displacement

    @property
    def end(self) -> float:
        return self.start + self.duration

    def add_to(self, t: float, out: list[list[float]]) -> None:
        """Add the move and its derivatives to ``out[order][joint]``."""
        if t <= self.start:
            return
        T = self.duration
        s = smooth_step((t - self.start) / T)
        for k in range(ORDERS):
            f = s[k] / T**k
            if f == 0.0:
                continue
            row = out[k]
            for i, d in enumerate(self.displacement):
                row[i] += d * f


@dataclass(frozen=True)
class LinkMotion:
    """q_d(t) = offset + sum of segments, with exact derivatives up to the 4th.

    Parameters
    ----------
    offset : tuple of float
        Constant link configuration, rad (also the configuration at t = 0).
    segments : tuple
        :class:`SinusoidSegment` and :class:`PointToPointSegment` instances.
    """

    offset: tuple[float, ...]
    segments: tuple = ()

    def __post_init__(self):
        offset = _check_vector("offset", self.offset)
        object.__setattr__(self, "offset", offset)
        segs = tuple(self.segments)
        for k, seg in enumerate(segs):
            if not isinstance(seg, SinusoidSegment | PointToPointSegment):
                raise TypeError(
                    f"segments[{k}] must be a SinusoidSegment or PointToPointSegment, "
                    f"got {type(seg).__name__}"
                )
            if len(seg.amplitudes) != len(offset):
                raise ValueError(
                    f"segments[{k}] has {len(seg.amplitudes)} joints, offset has {len(offset)}"
                )
        object.__setattr__(self, "segments", segs)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.offset)

    @property
    def end_time(self) -> float:
        """Time after which q_d is constant, s."""
        return max((s.end for s in self.segments), default=0.0)

    def derivatives(self, t: float) -> list[list[float]]:
        """``[q, dq, ddq, d3q, d4q]`` at time ``t`` (each a list of n floats; rad, rad/s^k)."""
        out = [list(self.offset)] + [[0.0] * self.n for _ in range(ORDERS - 1)]
        for seg in self.segments:
            seg.add_to(t, out)
        return out

    def flat(self, t: float) -> list[float]:
        """:meth:`derivatives` flattened order by order (length 5 n), the ``link_reference`` layout."""
        d = self.derivatives(t)
        return [v for row in d for v in row]


def hold(q) -> LinkMotion:
    """A motion that stays at configuration ``q`` (rad)."""
    return LinkMotion(offset=tuple(q))
