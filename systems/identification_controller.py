"""The discrete motor-side PD F_ident of the closed-loop identification experiments (Section III-A-1).

At every sample t_k = k Ts the controller reads the motor angles theta(t_k), measures them like an
incremental encoder (quantization to ``counts_per_revolution`` counts per revolution after the
reduction) plus additive white noise, and computes

    e_k = theta_0 + r_k - theta_meas,k
    u_k = u_0 + K_p e_k + K_d (e_k - e_{k-1}) / Ts

(F_ident(s) = K_p + K_d s with a backward-difference derivative). u_k is held over [t_k, t_k+1)
(zero-order hold): the output is discrete state. The reference offsets r_k and the noise samples
are numeric parameters of the Context (one table each, ``n_samples`` x n), so a new experiment
changes a Context, not the diagram. The discrete state is [k, r_k, theta_meas,k, u_k, e_k] and
the ``record`` output exposes [k, r_k, theta_meas,k, u_k] for logging (k lets the logger's
samples be matched to sample indices exactly).

With ``arms`` = N > 1 it is a batch of N independent controllers (:mod:`systems.arm_batch`):
ports, settings and state stacked over the arms ([k, r_k, theta_meas,k, u_k, e_k] with each
block N n long), the tables sample-major (row k holds the N arms' n values), and one numpy update
for all arms per sample, in the single controller's order of operations.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.arm_batch import arm_count, arm_selection
from systems.discrete_lti import check_period


class IdentificationController(LeafSystem):
    """Discrete PD F_ident with encoder quantization and white measurement noise.

    Parameters
    ----------
    n : int
        Number of joints (>= 1).
    sample_time : float
        Ts, s (> 0).
    n_samples : int
        Length of the reference and noise tables (samples, >= 1). Sample k uses row k.
    arms : int
        Number of independent controllers N (default 1).

    Ports
    -----
    Input ``motor_angle`` (rad). Outputs ``u`` (rad/s^2, held) and ``record`` (1 + 3n); N n and
    1 + 3 N n for a batch.

    Notes
    -----
    Numeric parameters: 0 = settings [theta_0 (n), u_0 (n), K_p (n, 1/s^2), K_d (n, 1/s),
    quantum (rad, 0 = no quantization)] per arm, 1 = reference table (n_samples x N n, rad,
    row-major), 2 = noise table (n_samples x N n, rad). Set them with :meth:`configure`.
    """

    def __init__(self, n: int, sample_time: float, n_samples: int, arms: int = 1):
        super().__init__()
        if not isinstance(n, int) or n < 1:
            raise ValueError(f"n must be an int >= 1, got {n!r}")
        ts = check_period("sample_time", sample_time)
        if not isinstance(n_samples, int) or n_samples < 1:
            raise ValueError(f"n_samples must be an int >= 1, got {n_samples!r}")
        arms = arm_count("arms", arms)
        self._n = n
        self._arms = arms
        self._ts = ts
        self._n_samples = n_samples
        m = n * arms
        self.DeclareNumericParameter(BasicVector(np.zeros((4 * n + 1) * arms)))
        self.DeclareNumericParameter(BasicVector(np.zeros(n_samples * m)))
        self.DeclareNumericParameter(BasicVector(np.zeros(n_samples * m)))
        x0 = np.zeros(1 + 4 * m)
        x0[0] = -1.0
        self._xd = self.DeclareDiscreteState(x0)
        self._theta = self.DeclareVectorInputPort("motor_angle", m)
        self.DeclarePeriodicDiscreteUpdateEvent(self._ts, 0.0,
                                                self._update if arms == 1 else self._batch_update)
        xd = {self.discrete_state_ticket(self._xd)}
        self.DeclareVectorOutputPort("u", m, self._calc_u, xd)
        self.DeclareVectorOutputPort("record", 1 + 3 * m, self._calc_record, xd)

    @property
    def n_samples(self) -> int:
        """Length of the reference and noise tables."""
        return self._n_samples

    @property
    def arms(self) -> int:
        """Number of controllers N in the batch."""
        return self._arms

    def configure(self, context, *, theta0, u0, kp, kd, quantum, reference, noise,
                  arm: int | None = None) -> None:
        """Store one experiment's settings in ``context`` and reset the discrete state.

        Parameters
        ----------
        theta0, u0 : array_like, shape (n,)
            Held motor configuration (rad) and feedforward input (rad/s^2).
        kp, kd : array_like, shape (n,)
            PD gains, 1/s^2 and 1/s (> 0).
        quantum : float
            Encoder resolution, rad (>= 0; 0 disables quantization).
        reference, noise : array_like, shape (n_samples, n)
            Reference offsets r_k and additive measurement noise, rad.
        arm : int, optional
            The arm of the batch to configure (its state restarts at rest, the others are
            untouched); None configures every arm with the same experiment.
        """
        n, N = self._n, self._n_samples
        vecs = {}
        for name, v in (("theta0", theta0), ("u0", u0), ("kp", kp), ("kd", kd)):
            a = np.asarray(v, dtype=float).reshape(-1)
            if a.shape != (n,) or not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must be {n} finite numbers, got {v!r}")
            vecs[name] = a
        for name in ("kp", "kd"):
            if np.any(vecs[name] <= 0):
                raise ValueError(f"{name} must be > 0, got {vecs[name]}")
        if not (math.isfinite(quantum) and quantum >= 0):
            raise ValueError(f"quantum must be >= 0 rad, got {quantum!r}")
        tables = {}
        for name, v in (("reference", reference), ("noise", noise)):
            a = np.asarray(v, dtype=float)
            if a.shape != (N, n) or not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must be finite with shape {(N, n)}, got {a.shape}")
            tables[name] = a
        selected = arm_selection("arm", arm, self._arms)
        settings = np.concatenate([vecs["theta0"], vecs["u0"], vecs["kp"], vecs["kd"], [quantum]])
        # write the selected arms' slices in place (a batch's tables are n_samples x N n)
        for index, values in ((0, settings[np.newaxis, :]), (1, tables["reference"][np.newaxis]),
                              (2, tables["noise"][np.newaxis])):
            target = context.get_mutable_numeric_parameter(index).get_mutable_value()
            if index == 0:
                target.reshape(self._arms, -1)[selected.start:selected.stop] = values
            else:
                target.reshape(N, self._arms, n)[:, selected.start:selected.stop] = values.transpose(1, 0, 2)
        m = n * self._arms
        x0 = np.array(context.get_discrete_state(self._xd).value())
        x0[0] = -1.0
        for a in selected:
            x0[1 + 2 * m + a * n:1 + 2 * m + (a + 1) * n] = vecs["u0"]
            x0[1 + 3 * m + a * n:1 + 3 * m + (a + 1) * n] = 0.0
        context.SetDiscreteState(self._xd, x0)

    def _update(self, context, discrete_state):
        n = self._n
        x = context.get_discrete_state(self._xd).value().tolist()
        k = int(round(x[0])) + 1
        if k >= self._n_samples:
            raise RuntimeError(
                f"IdentificationController: sample {k} beyond the {self._n_samples}-sample tables"
            )
        s = context.get_numeric_parameter(0).get_value().tolist()
        ref = context.get_numeric_parameter(1).get_value()[k * n:(k + 1) * n].tolist()
        noise = context.get_numeric_parameter(2).get_value()[k * n:(k + 1) * n].tolist()
        theta = self._theta.Eval(context).tolist()
        quantum = s[4 * n]
        kd_scale = 0.0 if k == 0 else 1.0 / self._ts  # no previous error at the first sample: no kick
        new = [float(k)] + [0.0] * (4 * n)
        for i in range(n):
            th = theta[i]
            if quantum > 0:
                th = quantum * math.floor(th / quantum + 0.5)
            th += noise[i]
            r = ref[i]
            e = s[i] + r - th
            new[1 + i] = r
            new[1 + n + i] = th
            de = (e - x[1 + 3 * n + i]) * kd_scale
            new[1 + 2 * n + i] = s[n + i] + s[2 * n + i] * e + s[3 * n + i] * de
            new[1 + 3 * n + i] = e
        discrete_state.get_mutable_vector(self._xd).SetFromVector(new)

    def _batch_update(self, context, discrete_state):
        # _update's expressions on arrays of N n entries (one per arm and joint)
        n, arms = self._n, self._arms
        m = n * arms
        x = context.get_discrete_state(self._xd).value()
        k = int(round(x[0])) + 1
        if k >= self._n_samples:
            raise RuntimeError(
                f"IdentificationController: sample {k} beyond the {self._n_samples}-sample tables"
            )
        s = context.get_numeric_parameter(0).get_value().reshape(arms, 4 * n + 1)
        ref = context.get_numeric_parameter(1).get_value()[k * m:(k + 1) * m]
        noise = context.get_numeric_parameter(2).get_value()[k * m:(k + 1) * m]
        theta = self._theta.Eval(context).reshape(arms, n)
        quantum = s[:, 4 * n:]
        coded = quantum > 0
        th = np.where(coded, quantum * np.floor(theta / np.where(coded, quantum, 1.0) + 0.5), theta)
        th = th.reshape(-1)
        th = th + noise
        e = s[:, :n].reshape(-1) + ref - th
        kd_scale = 0.0 if k == 0 else 1.0 / self._ts  # no previous error at the first sample: no kick
        de = (e - x[1 + 3 * m:]) * kd_scale
        u = s[:, n:2 * n].reshape(-1) + s[:, 2 * n:3 * n].reshape(-1) * e + s[:, 3 * n:4 * n].reshape(-1) * de
        discrete_state.get_mutable_vector(self._xd).SetFromVector(np.concatenate([[float(k)], ref, th, u, e]))

    def _calc_u(self, context, output):
        m = self._n * self._arms
        output.SetFromVector(context.get_discrete_state(self._xd).value()[1 + 2 * m:1 + 3 * m])

    def _calc_record(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._xd).value()[:1 + 3 * self._n * self._arms])
