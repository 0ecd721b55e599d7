"""Dependency-free C99 code of the discrete preview H-infinity law (Fig. 4) and of eq (4).

``export_c(law, arm, out_dir, name)`` writes ``<name>.h`` and ``<name>.c``. Per sample k, on the
real-time target (Ts = the controller file's sample time)::

    theta[k]   <- encoders                       (motor angles, rad)
    dtheta[k]  = (theta[k] - theta[k-1]) / Ts    (the loop's backward difference, rad/s)
    name_step(&s, theta_ahead[k], theta[k], u)   (u in rad/s^2)
    name_compensate(theta[k], dtheta[k], u, tau) (eq (4), N m)
    apply tau, hold it until t = (k + 1) Ts

``name_step`` is exactly the Drake ``PreviewHinfController`` with the delay line of
``diagrams.loops.preview`` in front: theta_ref[k] = theta_ahead[k - Na] (a ring buffer of Na
samples, none for Na = 0), w = [theta_ahead, theta_ref, theta], u = C x + D w, then
x <- A x + B w, with the LeafSystem's own stacked (A, B, C, D) (each block balanced), stored as
one dense array per diagonal block of A (one block per H_fb,i, one per H_ff,i or one for the
n x n H_ff; constant sizes, which the compiler vectorizes) and sparse rows for B, C, D.
Start-up: ``name_init`` zeroes everything; ``name_reset(s, theta0)`` fills the delay line with
theta0 and puts the controller at rest with zero effort; ``name_hold(s, theta0, u0)`` does the
same with the integrators holding u0, which is how the Drake loops start (the controller "has
been holding the arm", :meth:`diagrams.loops.closed_loop.ClosedLoop.run`). The rest state is the linear
map x = R [theta0; u0], R the least-squares solution of x = A x + B w, C x + D w = u0 with
w = [theta0, theta0, theta0], computed here once.

``name_compensate`` is eq (4), tau = (M_L(theta) + J) u + C(theta, dtheta) dtheta + tau_G(theta),
with the estimate's rigid parameters as constants (2-link arms only: the closed form of
:func:`systems.rigid_body.rigid_terms_2link`). ``name_rest_input(theta0, tau0, u0)`` is its
inverse at rest (dtheta = 0): u0 = (M_L(theta0) + J)^-1 (tau0 - tau_G(theta0)), the u that
``name_hold`` needs for a bumpless start from the torque tau0 (N m) holding the arm at theta0.

The header documents every function (inputs, units, when to call it). Every constant is written
in its shortest round-trip form (``repr``: ``0.004``, not ``0.0040000000000000001``; the exact
double back). No allocation, no global state, no library beyond ``math.h``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from systems.arm_parameters import ArmParameters
from systems.preview_hinf_controller import PreviewHinfController

NAME_PATTERN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]{0,62}$")
"""A C identifier (the prefix of every exported symbol)."""


def _name(name: str, what: str) -> str:
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        raise ValueError(f"{what} must be a C identifier (letters, digits, _; not starting with a digit), "
                         f"got {name!r}")
    return name


def _num(v: float) -> str:
    """``v`` as a C double literal in its shortest round-trip form (``repr``: ``0.004``, ``2.0``,
    ``1e-05``); ``ValueError`` for a non-finite value."""
    v = float(v)
    if not np.isfinite(v):
        raise ValueError(f"non-finite constant {v!r} in the exported controller")
    return repr(v)


def _array(ctype: str, name: str, values) -> str:
    vals = [_num(v) if ctype == "double" else str(int(v)) for v in values] or ["0"]
    lines, line = [], "    "
    for v in vals:
        if len(line) + len(v) + 2 > 100:
            lines.append(line.rstrip())
            line = "    "
        line += v + ", "
    lines.append(line.rstrip().rstrip(","))
    return f"static const {ctype} {name}[{len(vals)}] = {{\n" + "\n".join(lines) + "\n};\n"


def _csr(prefix: str, M: np.ndarray) -> str:
    """Sparse rows of M: row pointers, column indices, values (exact zeros dropped)."""
    ptr, idx, val = [0], [], []
    for row in M:
        nz = np.nonzero(row)[0]
        idx += nz.tolist()
        val += row[nz].tolist()
        ptr.append(len(idx))
    return (_array("int", f"{prefix}_ptr", ptr) + _array("int", f"{prefix}_idx", idx)
            + _array("double", f"{prefix}_val", val))


def _blocks(prefix: str, A: np.ndarray, orders) -> tuple[str, str]:
    """Dense column-major arrays of the diagonal blocks of A (sizes ``orders``) and the C loops
    applying them column by column, ax[o + i] += A_b[i][j] x[o + j] for j = 0, 1, ...: each
    ax[i] is summed in the order of a row product, and the inner loop over i has a constant
    length and no reduction, so the compiler vectorizes it without reassociating sums."""
    decl, code, o = [], [], 0
    off = A.copy()
    for b, m in enumerate(orders):
        if m == 0:
            continue
        blk = A[o:o + m, o:o + m]
        off[o:o + m, o:o + m] = 0.0
        decl.append(_array("double", f"{prefix}_A{b}", blk.T.ravel()))
        code.append(f"""    for (i = 0; i < {m}; ++i) {{
        ax[{o} + i] = 0.0;
    }}
    for (j = 0; j < {m}; ++j) {{
        const double xj = s->x[{o} + j];
        for (i = 0; i < {m}; ++i) {{
            ax[{o} + i] += {prefix}_A{b}[j * {m} + i] * xj;
        }}
    }}
""")
        o += m
    if np.any(off != 0.0):
        raise ValueError("the stacked controller is not block diagonal by its block orders")
    return "".join(decl), "".join(code)


def rest_map(A, B, C, D, n: int) -> np.ndarray:
    """R with x_rest = R [theta0; u0]: least squares of (I - A) x = B w, C x = u0 - D w,
    w = [theta0; theta0; theta0] (as :meth:`PreviewHinfController.rest_state`)."""
    N = A.shape[0]
    W3 = np.vstack([np.eye(n)] * 3)
    lhs = np.vstack([np.eye(N) - A, C])
    rhs = np.block([[B @ W3, np.zeros((N, n))], [-D @ W3, np.eye(n)]])
    return np.linalg.lstsq(lhs, rhs, rcond=None)[0]


def _compensator(p: str, arm: ArmParameters) -> str:
    if arm.n != 2:
        raise ValueError(f"the compensator export has the closed form of a 2-link arm, got n = {arm.n}")
    l1, l2 = arm.link_lengths
    m1, m2 = arm.masses
    c1, c2 = arm.centers_of_mass
    i1, i2 = arm.inertias
    j1, j2 = arm.rotor_inertias
    mp, g = arm.payload, arm.gravity
    a2 = m2 * c2 * c2 + mp * l2 * l2 + i2
    b = m2 * l1 * c2 + mp * l1 * l2
    a1 = m1 * c1 * c1 + i1 + (m2 + mp) * l1 * l1
    g1 = (m1 * c1 + (m2 + mp) * l1) * g
    g2 = (m2 * c2 + mp * l2) * g
    return f"""
void {p}_compensate(const double *theta, const double *dtheta, const double *u, double *tau)
{{
    /* eq (4) with the estimate's rigid parameters: M_L = [[a1 + a2 + 2 b c2, a2 + b c2], [a2 + b c2, a2]] */
    const double a1 = {_num(a1)}, a2 = {_num(a2)}, b = {_num(b)};
    const double j1 = {_num(j1)}, j2 = {_num(j2)}, g1 = {_num(g1)}, g2 = {_num(g2)};
    const double cq2 = cos(theta[1]), sq2 = sin(theta[1]);
    const double m11 = a1 + a2 + 2.0 * b * cq2, m12 = a2 + b * cq2, m22 = a2;
    const double hs = b * sq2;
    const double h1 = -hs * (2.0 * dtheta[0] * dtheta[1] + dtheta[1] * dtheta[1]);
    const double h2 = hs * dtheta[0] * dtheta[0];
    const double tg2 = g2 * cos(theta[0] + theta[1]);
    const double tg1 = g1 * cos(theta[0]) + tg2;
    tau[0] = (m11 + j1) * u[0] + m12 * u[1] + h1 + tg1;
    tau[1] = m12 * u[0] + (m22 + j2) * u[1] + h2 + tg2;
}}

void {p}_rest_input(const double *theta0, const double *tau0, double *u0)
{{
    /* eq (4) at rest (dtheta = 0) solved for u: (M_L(theta0) + J) u0 = tau0 - tau_G(theta0) */
    const double a1 = {_num(a1)}, a2 = {_num(a2)}, b = {_num(b)};
    const double j1 = {_num(j1)}, j2 = {_num(j2)}, g1 = {_num(g1)}, g2 = {_num(g2)};
    const double cq2 = cos(theta0[1]);
    const double k11 = a1 + a2 + 2.0 * b * cq2 + j1, k12 = a2 + b * cq2, k22 = a2 + j2;
    const double tg2 = g2 * cos(theta0[0] + theta0[1]);
    const double tg1 = g1 * cos(theta0[0]) + tg2;
    const double r1 = tau0[0] - tg1, r2 = tau0[1] - tg2;
    const double det = k11 * k22 - k12 * k12;
    u0[0] = (k22 * r1 - k12 * r2) / det;
    u0[1] = (k11 * r2 - k12 * r1) / det;
}}
"""


def export_c(law, arm: ArmParameters | None, out_dir, name: str = "elastic_hinf",
             remainder: bool = False, estimate: ArmParameters | None = None) -> tuple[Path, Path]:
    """Write ``<name>.h`` and ``<name>.c`` into ``out_dir`` (module docstring).

    Parameters
    ----------
    law : design.control.law.PreviewLaw
        The discrete law (``ControllerFile.law``).
    arm : ArmParameters or None
        The estimated arm of the compensator (rigid parameters and rotor inertias); None omits
        ``name_compensate``.
    out_dir : path
    name : str
        Prefix of every symbol and of the file names.
    remainder : bool
        Also write ``name_remainder_rest`` and ``name_remainder``, the nonlinear remainder
        feedforward of :mod:`systems.residual_feedforward` with ``estimate`` (default ``arm``:
        its rigid and elastic parameters), linearized at the law's q_0 (2-link arms; needs ``arm``).
    estimate : ArmParameters or None
        The remainder's estimated arm (the identified K, F_v, F_vm with ``arm``'s rigid model).
    """
    p = _name(name, "name")
    if arm is not None and arm.n != law.n:
        raise ValueError(f"the arm has {arm.n} joints, the controller {law.n}")
    if remainder and (arm is None or arm.n != 2):
        raise ValueError("the remainder feedforward export needs the 2-link estimated arm")
    ctrl = PreviewHinfController.from_law(law)
    A, B, C, D = ctrl.stacked_matrices()
    n, na, N = law.n, law.anticipation_samples, A.shape[0]
    a_decl, a_code = _blocks(p, A, ctrl.orders)
    R = rest_map(A, B, C, D, n)
    header = _header_file(p, law, n, na, N, with_compensator=arm is not None, with_remainder=remainder)
    top = (f'/* {p}.c: generated by elastic-hinf export; the functions declared and documented in {p}.h. */\n'
           '#include <math.h>\n\n')
    top += f'#include "{p}.h"\n\n'
    body = [top,
            a_decl, _csr(f"{p}_B", B), _csr(f"{p}_C", C), _csr(f"{p}_D", D),
            _array("double", f"{p}_R", R.ravel()),
            _spmv_code(p), _init_code(p), _hold_code(p, n, na, N), _reset_code(p, n),
            _step_code(p, n, na, N, a_code),
            "" if arm is None else _compensator(p, arm),
            "" if not remainder else _remainder_code(
                p, remainder_constants(arm if estimate is None else estimate, law.nominal_configuration,
                                       law.sample_time), law.sample_time)]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    h, c = out / f"{p}.h", out / f"{p}.c"
    h.write_text(header)
    c.write_text("".join(body))
    return h, c


def _header_file(p: str, law, n: int, na: int, N: int, with_compensator: bool,
                 with_remainder: bool = False) -> str:
    """The text of ``<p>.h``: sizes, the state struct and every function, each documented
    (inputs, units, when to call it)."""
    guard = f"{p.upper()}_H"
    P = p.upper()
    ts = _num(law.sample_time)
    compensate = "" if not with_compensator else f"""
/* Rigid compensator of eq (4), every sample right after {p}_step:
 *   tau = (M_L(theta) + J) u + C(theta, dtheta) dtheta + tau_G(theta)
 * with the rigid parameters and rotor inertias of the arm the controller file records.
 * theta: measured motor angles, rad, length {P}_N (the same as given to {p}_step);
 * dtheta: motor velocities, rad/s, the backward difference (theta[k] - theta[k-1]) / {P}_SAMPLE_TIME
 *   (at the first sample theta[k-1] = theta0, so dtheta = 0);
 * u: the output of {p}_step, rad/s^2; tau: output, the motor torques to apply, N m, held until
 *   the next sample. */
void {p}_compensate(const double *theta, const double *dtheta, const double *u, double *tau);

/* The u0 of {p}_hold for a bumpless start, once before the first sample: eq (4) at rest
 * (dtheta = 0) solved for u, u0 = (M_L(theta0) + J)^-1 (tau0 - tau_G(theta0)), so that
 * {p}_compensate(theta0, 0, u0) gives back tau0.
 * theta0: motor angles at rest, rad; tau0: the torques holding the arm there now (the last
 *   torques the robot's own controller sent), N m; u0: output, rad/s^2. All of length {P}_N. */
void {p}_rest_input(const double *theta0, const double *tau0, double *u0);
"""
    remainder_flag = "" if not with_remainder else (
        f"#define {P}_REMAINDER 1      /* {p}_remainder is exported: add its u_res to u (coupled) */\n")
    if with_remainder:
        compensate += f"""
/* The nonlinear remainder feedforward of the coupled loop, u_res = u* - u_lin: what the linear
 * H_ff cannot supply of the elastic arm's exact inverse (the products of deflection and motion),
 * with the estimated arm the controller file records (rigid and elastic parameters), linearized
 * at the H_ff's configuration q0. u_total = u + u_res goes to {p}_compensate in place of u.
 * jet: the desired LINK motion at mid-sample t_k + Ts/2, 10 values: q_d[2], dq_d[2], ddq_d[2],
 *   d3q_d[2], d4q_d[2] (rad, rad/s, rad/s^2, rad/s^3, rad/s^4), i.e. jet[2 k + i] is the k-th
 *   derivative of joint i; u_res: output, rad/s^2. */
typedef struct {{
    double x[4];               /* the link-deflection filter: dq (rad), its rate (rad/s) */
}} {p}_remainder_state;

/* Once at start-up, with the motion at rest at its first configuration: the filter at rest and
 * u_res_rest, the remainder there (rad/s^2); give {p}_hold u0 - u_res_rest so that the first
 * u + u_res is u0. jet: as for {p}_remainder, at t_0 + Ts/2. */
void {p}_remainder_rest({p}_remainder_state *rs, const double *jet, double *u_res);

/* Every sample, after {p}_step: u_res for the sample (rad/s^2), then the filter's update. */
void {p}_remainder({p}_remainder_state *rs, const double *jet, double *u_res);
"""
    return f"""/* {p}.h: discrete preview H-infinity controller (Fig. 4) and rigid compensator (eq (4)),
 * generated by elastic-hinf export.
 *
 * Law: u = H_fb (theta_ref - theta) + H_ff theta_ahead, theta_ref[k] = theta_ahead[k - {P}_NA]
 * (structure {law.structure}), run every {P}_SAMPLE_TIME = {ts} s. Units: angles in rad, u in
 * rad/s^2 (the compensator's acceleration input), tau in N m. Arrays are of length {P}_N, in
 * joint order.
 *
 * Calling sequence: once at start-up, with the arm at rest at theta0 under the torques tau0,
 * {p}_rest_input(theta0, tau0, u0), then {p}_hold(&s, theta0, u0) and theta_prev = theta0.
 * Every sample k: read theta, dtheta = (theta - theta_prev) / {P}_SAMPLE_TIME, theta_prev = theta,
 * {p}_step(&s, theta_ahead, theta, u), {p}_compensate(theta, dtheta, u, tau), apply tau.
 * No allocation, no global state: one {p}_state per robot. */
#ifndef {guard}
#define {guard}

#define {P}_N {n}              /* joints */
#define {P}_NA {na}             /* preview horizon Na, samples */
#define {P}_NX {N}             /* controller states */
#define {P}_SAMPLE_TIME {ts}   /* Ts, s: the period at which {p}_step must be called */
{remainder_flag}
typedef struct {{
    double x[{max(N, 1)}];          /* controller state (H_fb blocks, then H_ff) */
    double delay[{max(na * n, 1)}];      /* theta_ahead of the last NA samples, ring buffer */
    int head;                  /* oldest entry of the ring buffer */
}} {p}_state;

/* Zero the state and the delay line. {p}_hold and {p}_reset call it; use it alone only to
 * start from an all-zero state (theta_ahead = 0 for the last {P}_NA samples, zero effort). */
void {p}_init({p}_state *s);

/* Start at rest with zero effort, once before the first sample: as {p}_hold with u0 = 0.
 * theta_ahead0: the motor reference at start-up, rad (the measured motor angles at rest).
 * Bumpless only where the arm needs no holding torque beyond gravity compensation by eq (4). */
void {p}_reset({p}_state *s, const double *theta_ahead0);

/* Start at rest, once before the first sample: the delay line filled with theta_ahead0 (rad,
 * the motor angles at rest, which the reference must start from) and the controller's state at
 * the rest state whose output is u0 (rad/s^2) with theta = theta_ref = theta_ahead = theta_ahead0,
 * so the first {p}_step returns u0. {p}_rest_input gives the u0 of the torque holding the arm. */
void {p}_hold({p}_state *s, const double *theta_ahead0, const double *u0);

/* One sample of the law, every {P}_SAMPLE_TIME s, right after reading the encoders.
 * theta_ahead: the motor reference {P}_NA samples ahead, theta_d(t_k + {P}_NA Ts), rad;
 * theta: the measured motor angles at t_k, rad; u: output, rad/s^2, the input of {p}_compensate.
 * Keeps the delay line itself (theta_ref[k] = theta_ahead[k - {P}_NA]) and updates the state. */
void {p}_step({p}_state *s, const double *theta_ahead, const double *theta, double *u);
{compensate}
#endif
"""


def _spmv_code(p: str) -> str:
    """C of ``<p>_spmv``, the product of a sparse-row matrix and a vector."""
    return f"""
static void {p}_spmv(const int *ptr, const int *idx, const double *val, int rows, const double *v,
                    double *out)
{{
    int r, k;
    for (r = 0; r < rows; ++r) {{
        double acc = 0.0;
        for (k = ptr[r]; k < ptr[r + 1]; ++k) {{
            acc += val[k] * v[idx[k]];
        }}
        out[r] = acc;
    }}
}}
"""


def _init_code(p: str) -> str:
    """C of ``<p>_init``: everything zero."""
    return f"""
void {p}_init({p}_state *s)
{{
    int i;
    for (i = 0; i < (int)(sizeof s->x / sizeof s->x[0]); ++i) {{
        s->x[i] = 0.0;
    }}
    for (i = 0; i < (int)(sizeof s->delay / sizeof s->delay[0]); ++i) {{
        s->delay[i] = 0.0;
    }}
    s->head = 0;
}}
"""


def _hold_code(p: str, n: int, na: int, N: int) -> str:
    """C of ``<p>_hold``: the rest state x = R [theta0; u0] and the delay line filled with theta0."""
    return f"""
void {p}_hold({p}_state *s, const double *theta_ahead0, const double *u0)
{{
    int i, j;
    double v[2 * {n}];
    {p}_init(s);
    for (j = 0; j < {n}; ++j) {{
        v[j] = theta_ahead0[j];
        v[{n} + j] = u0[j];
    }}
    for (i = 0; i < {N}; ++i) {{
        double acc = 0.0;
        for (j = 0; j < 2 * {n}; ++j) {{
            acc += {p}_R[i * 2 * {n} + j] * v[j];
        }}
        s->x[i] = acc;
    }}
    for (i = 0; i < {na}; ++i) {{
        for (j = 0; j < {n}; ++j) {{
            s->delay[i * {n} + j] = theta_ahead0[j];
        }}
    }}
}}
"""


def _reset_code(p: str, n: int) -> str:
    """C of ``<p>_reset``: ``<p>_hold`` with zero effort."""
    return f"""
void {p}_reset({p}_state *s, const double *theta_ahead0)
{{
    double zero[{n}] = {{0.0}};
    {p}_hold(s, theta_ahead0, zero);
}}
"""


def _step_code(p: str, n: int, na: int, N: int, a_code: str) -> str:
    """C of ``<p>_step``: the delay line, u = C x + D w, then x <- A x + B w (``a_code``: A's blocks)."""
    return f"""
void {p}_step({p}_state *s, const double *theta_ahead, const double *theta, double *u)
{{
    double w[3 * {n}], cx[{n}], dw[{n}], ax[{max(N, 1)}], bw[{max(N, 1)}];
    int i, j;
    for (i = 0; i < {n}; ++i) {{
        w[i] = theta_ahead[i];
        w[{n} + i] = {f"s->delay[s->head * {n} + i]" if na else "theta_ahead[i]"};
        w[2 * {n} + i] = theta[i];
    }}
{f'''    for (i = 0; i < {n}; ++i) {{
        s->delay[s->head * {n} + i] = theta_ahead[i];
    }}
    s->head = (s->head + 1) % {na};
''' if na else ""}    {p}_spmv({p}_C_ptr, {p}_C_idx, {p}_C_val, {n}, s->x, cx);
    {p}_spmv({p}_D_ptr, {p}_D_idx, {p}_D_val, {n}, w, dw);
    for (i = 0; i < {n}; ++i) {{
        u[i] = cx[i] + dw[i];
    }}
{a_code}    {p}_spmv({p}_B_ptr, {p}_B_idx, {p}_B_val, {N}, w, bw);
    for (i = 0; i < {N}; ++i) {{
        s->x[i] = ax[i] + bw[i];
    }}
}}
"""


def state_bytes(law) -> int:
    """An upper bound of ``sizeof(name_state)`` (s, delay as doubles, the ring index, padding)."""
    nx = PreviewHinfController.from_law(law).stacked_matrices()[0].shape[0]
    return 8 * (max(nx, 1) + max(law.anticipation_samples * law.n, 1)) + 16


def compile_library(c_file, lib_file, cc: str | None = None, flags=("-std=c99", "-O2")):
    """Compile an exported ``.c`` into a shared library and load it (``ctypes.CDLL``); raises
    ``RuntimeError`` with the compiler's message on failure."""
    import ctypes
    import shutil
    import subprocess

    cc = cc or shutil.which("cc")
    if cc is None:
        raise RuntimeError("no C compiler 'cc' found")
    proc = subprocess.run([cc, *flags, "-shared", "-fPIC", str(c_file), "-o", str(lib_file), "-lm"],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{cc} failed on {c_file}:\n{proc.stderr}")
    return ctypes.CDLL(str(lib_file))


def remainder_constants(arm: ArmParameters, configuration, sample_time: float) -> dict:
    """The constants of the exported remainder feedforward: those
    :class:`systems.residual_feedforward.NonlinearResidualFeedforward` derives for ``arm`` (the
    estimate: rigid and elastic parameters), linearized at ``configuration`` (q_0, rad) for the
    sample time (s): the parameter vector, theta_0, u_0, J_u, J_theta, the rest point, the
    filter's ZOH matrices Ad, Bd and -A^-1 B (the static dq of a motion at rest)."""
    from systems.references import LinkMotion
    from systems.residual_feedforward import NonlinearResidualFeedforward

    q0 = np.zeros(arm.n) if configuration is None else np.asarray(configuration, dtype=float)
    res = NonlinearResidualFeedforward(LinkMotion(tuple(q0.tolist()), ()), arm, sample_time, q0)
    d = res.linearization(res.CreateDefaultContext())
    keys = {"v": "v", "theta0": "theta0", "u0": "u0", "J_u": "J_u", "J_theta": "J_theta_rows",
            "rest": "rest", "Ad": "Ad", "Bd": "Bd"}
    out = {k: np.asarray(d[key], dtype=float) for k, key in keys.items()}
    out["static"] = -np.linalg.solve(d["A"], d["B"])
    return out


def _remainder_code(p: str, k: dict, ts: float) -> str:
    """C of ``<p>_remainder_rest`` and ``<p>_remainder`` (2-link arms): the port of
    :func:`systems.inverse_elastic_model.motor_reference` (jets: value, first and second time
    derivative) and of :meth:`NonlinearResidualFeedforward._terms`, with ``k``'s constants."""
    v = k["v"]
    num = _num
    names = (("Ju", "J_u"), ("Jth", "J_theta"), ("rest", "rest"), ("Ad", "Ad"), ("Bd", "Bd"),
             ("static", "static"))
    consts = "".join(_array("double", f"{p}_rem_{name}", k[key].ravel()) for name, key in names)
    l1, l2, m1, m2, c1, c2, i1, i2 = (float(x) for x in v[:8])
    mp, g = float(v[16]), float(v[17])
    a2 = m2 * c2 * c2 + mp * l2 * l2 + i2
    b = m2 * l1 * c2 + mp * l1 * l2
    a1 = m1 * c1 * c1 + i1 + (m2 + mp) * l1 * l1
    g1c, g2c = (m1 * c1 + (m2 + mp) * l1) * g, (m2 * c2 + mp * l2) * g
    j1, j2, k1, k2, fv1, fv2, fm1, fm2 = (float(v[i]) for i in (8, 9, 10, 11, 12, 13, 14, 15))
    return consts + f"""
/* jets (value, first and second time derivative) of the remainder's inverse elastic model */
static void {p}_jmul(const double *a, const double *b, double *o)
{{
    const double o0 = a[0] * b[0], o1 = a[1] * b[0] + a[0] * b[1];
    const double o2 = a[2] * b[0] + 2.0 * a[1] * b[1] + a[0] * b[2];
    o[0] = o0; o[1] = o1; o[2] = o2;
}}

static void {p}_jcos(const double *a, double *o)
{{
    const double c = cos(a[0]), s = sin(a[0]);
    o[0] = c; o[1] = -s * a[1]; o[2] = -c * a[1] * a[1] - s * a[2];
}}

static void {p}_jsin(const double *a, double *o)
{{
    const double c = cos(a[0]), s = sin(a[0]);
    o[0] = s; o[1] = c * a[1]; o[2] = -s * a[1] * a[1] + c * a[2];
}}

/* r = u* - u0 - J_u (x - x_rest) and nl = theta_d - theta0 - J_theta [q - q0, dq, ddq] at the jet */
static void {p}_rem_terms(const double *jet, double *r, double *nl)
{{
    static const double q0[2] = {{{num(k["rest"][6])}, {num(k["rest"][7])}}};
    static const double th0[2] = {{{num(k["theta0"][0])}, {num(k["theta0"][1])}}};
    static const double u0[2] = {{{num(k["u0"][0])}, {num(k["u0"][1])}}};
    const double a1 = {num(a1)}, a2 = {num(a2)}, b = {num(b)}, g1c = {num(g1c)}, g2c = {num(g2c)};
    const double j1 = {num(j1)}, j2 = {num(j2)}, k1 = {num(k1)}, k2 = {num(k2)};
    const double fv1 = {num(fv1)}, fv2 = {num(fv2)}, fm1 = {num(fm1)}, fm2 = {num(fm2)};
    double q1[3], q2[3], dq1[3], dq2[3], dd1[3], dd2[3], c2j[3], s2j[3], m11[3], m12[3], hs[3];
    double t1[3], t2[3], h1[3], h2[3], q12[3], g1[3], g2[3], f1[3], f2[3], e1[3], e2[3], ca[3];
    double th[2], dth[2], ddth[2], x[8], dx[8], link[6], u[2];
    double cq2, sq2, n11, n12, n22, hh1, hh2, tg1, tg2, bb1, bb2, aa11, aa22, det;
    int i, j;
    q1[0] = jet[0]; q1[1] = jet[2]; q1[2] = jet[4];
    q2[0] = jet[1]; q2[1] = jet[3]; q2[2] = jet[5];
    dq1[0] = jet[2]; dq1[1] = jet[4]; dq1[2] = jet[6];
    dq2[0] = jet[3]; dq2[1] = jet[5]; dq2[2] = jet[7];
    dd1[0] = jet[4]; dd1[1] = jet[6]; dd1[2] = jet[8];
    dd2[0] = jet[5]; dd2[1] = jet[7]; dd2[2] = jet[9];
    {p}_jcos(q2, c2j);
    {p}_jsin(q2, s2j);
    for (i = 0; i < 3; ++i) {{
        m11[i] = (i == 0 ? a1 + a2 : 0.0) + 2.0 * b * c2j[i];
        m12[i] = (i == 0 ? a2 : 0.0) + b * c2j[i];
        hs[i] = b * s2j[i];
        q12[i] = q1[i] + q2[i];
    }}
    {p}_jmul(dq1, dq2, t1);
    {p}_jmul(dq2, dq2, t2);
    for (i = 0; i < 3; ++i) {{
        t1[i] = 2.0 * t1[i] + t2[i];
    }}
    {p}_jmul(hs, t1, h1);
    {p}_jmul(dq1, dq1, t2);
    {p}_jmul(hs, t2, h2);
    {p}_jcos(q12, ca);
    {p}_jcos(q1, g1);
    for (i = 0; i < 3; ++i) {{
        h1[i] = -h1[i];
        g2[i] = g2c * ca[i];
        g1[i] = g1c * g1[i] + g2[i];
    }}
    {p}_jmul(m11, dd1, e1);
    {p}_jmul(m12, dd2, e2);
    for (i = 0; i < 3; ++i) {{
        f1[i] = e1[i] + e2[i] + h1[i] + g1[i] + fv1 * dq1[i];
    }}
    {p}_jmul(m12, dd1, e1);
    for (i = 0; i < 3; ++i) {{
        f2[i] = e1[i] + a2 * dd2[i] + h2[i] + g2[i] + fv2 * dq2[i];
    }}
    th[0] = jet[0] + f1[0] / k1; th[1] = jet[1] + f2[0] / k2;
    dth[0] = jet[2] + f1[1] / k1; dth[1] = jet[3] + f2[1] / k2;
    ddth[0] = jet[4] + f1[2] / k1; ddth[1] = jet[5] + f2[2] / k2;
    /* u of eq (4) producing the torque of eq (2) at x = [ddtheta, dtheta, theta, q] */
    x[0] = ddth[0]; x[1] = ddth[1]; x[2] = dth[0]; x[3] = dth[1];
    x[4] = th[0]; x[5] = th[1]; x[6] = jet[0]; x[7] = jet[1];
    cq2 = cos(x[5]);
    sq2 = sin(x[5]);
    n11 = a1 + a2 + 2.0 * b * cq2;
    n12 = a2 + b * cq2;
    n22 = a2;
    hh1 = -(b * sq2) * (2.0 * x[2] * x[3] + x[3] * x[3]);
    hh2 = (b * sq2) * x[2] * x[2];
    tg2 = g2c * cos(x[4] + x[5]);
    tg1 = g1c * cos(x[4]) + tg2;
    bb1 = j1 * x[0] + fm1 * x[2] + k1 * (x[4] - x[6]) - hh1 - tg1;
    bb2 = j2 * x[1] + fm2 * x[3] + k2 * (x[5] - x[7]) - hh2 - tg2;
    aa11 = n11 + j1;
    aa22 = n22 + j2;
    det = aa11 * aa22 - n12 * n12;
    u[0] = (aa22 * bb1 - n12 * bb2) / det;
    u[1] = (aa11 * bb2 - n12 * bb1) / det;
    for (j = 0; j < 8; ++j) {{
        dx[j] = x[j] - {p}_rem_rest[j];
    }}
    link[0] = jet[0] - q0[0]; link[1] = jet[1] - q0[1];
    link[2] = jet[2]; link[3] = jet[3]; link[4] = jet[4]; link[5] = jet[5];
    for (i = 0; i < 2; ++i) {{
        double acc = 0.0, acc2 = 0.0;
        for (j = 0; j < 8; ++j) {{
            acc += {p}_rem_Ju[i * 8 + j] * dx[j];
        }}
        r[i] = u[i] - u0[i] - acc;
        for (j = 0; j < 6; ++j) {{
            acc2 += {p}_rem_Jth[i * 6 + j] * link[j];
        }}
        nl[i] = th[i] - th0[i] - acc2;
    }}
}}

static void {p}_rem_output(const {p}_remainder_state *rs, const double *r, double *u_res)
{{
    const double dq0 = rs->x[0] + {num(0.5 * ts)} * rs->x[2], dq1 = rs->x[1] + {num(0.5 * ts)} * rs->x[3];
    u_res[0] = r[0] - ({p}_rem_Ju[6] * dq0 + {p}_rem_Ju[7] * dq1);
    u_res[1] = r[1] - ({p}_rem_Ju[14] * dq0 + {p}_rem_Ju[15] * dq1);
}}

void {p}_remainder_rest({p}_remainder_state *rs, const double *jet, double *u_res)
{{
    double r[2], nl[2];
    int i;
    {p}_rem_terms(jet, r, nl);
    for (i = 0; i < 4; ++i) {{
        rs->x[i] = {p}_rem_static[i * 2] * nl[0] + {p}_rem_static[i * 2 + 1] * nl[1];
    }}
    {{
        const double dq0 = rs->x[0], dq1 = rs->x[1];
        u_res[0] = r[0] - ({p}_rem_Ju[6] * dq0 + {p}_rem_Ju[7] * dq1);
        u_res[1] = r[1] - ({p}_rem_Ju[14] * dq0 + {p}_rem_Ju[15] * dq1);
    }}
}}

void {p}_remainder({p}_remainder_state *rs, const double *jet, double *u_res)
{{
    double r[2], nl[2], x[4];
    int i;
    {p}_rem_terms(jet, r, nl);
    {p}_rem_output(rs, r, u_res);
    for (i = 0; i < 4; ++i) {{
        const double *ad = {p}_rem_Ad + i * 4, *bd = {p}_rem_Bd + i * 2;
        x[i] = ad[0] * rs->x[0] + ad[1] * rs->x[1] + ad[2] * rs->x[2] + ad[3] * rs->x[3]
            + bd[0] * nl[0] + bd[1] * nl[1];
    }}
    for (i = 0; i < 4; ++i) {{
        rs->x[i] = x[i];
    }}
}}
"""
