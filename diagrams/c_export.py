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


def export_c(law, arm: ArmParameters | None, out_dir, name: str = "elastic_hinf") -> tuple[Path, Path]:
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
    """
    p = _name(name, "name")
    if arm is not None and arm.n != law.n:
        raise ValueError(f"the arm has {arm.n} joints, the controller {law.n}")
    ctrl = PreviewHinfController.from_law(law)
    A, B, C, D = ctrl.stacked_matrices()
    n, na, N = law.n, law.anticipation_samples, A.shape[0]
    a_decl, a_code = _blocks(p, A, ctrl.orders)
    R = rest_map(A, B, C, D, n)
    header = _header_file(p, law, n, na, N, with_compensator=arm is not None)
    top = (f'/* {p}.c: generated by elastic-hinf export; the functions declared and documented in {p}.h. */\n'
           '#include <math.h>\n\n')
    top += f'#include "{p}.h"\n\n'
    body = [top,
            a_decl, _csr(f"{p}_B", B), _csr(f"{p}_C", C), _csr(f"{p}_D", D),
            _array("double", f"{p}_R", R.ravel()),
            _spmv_code(p), _init_code(p), _hold_code(p, n, na, N), _reset_code(p, n),
            _step_code(p, n, na, N, a_code),
            "" if arm is None else _compensator(p, arm)]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    h, c = out / f"{p}.h", out / f"{p}.c"
    h.write_text(header)
    c.write_text("".join(body))
    return h, c


def _header_file(p: str, law, n: int, na: int, N: int, with_compensator: bool) -> str:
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
