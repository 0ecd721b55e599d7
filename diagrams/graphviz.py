"""Pictures of the closed-loop diagrams from Drake's own Graphviz output.

:func:`write_diagram_graphviz` writes ``diagram.GetGraphvizString()`` to a ``.dot`` file and, only
if a renderer exists (Graphviz's ``dot``, or the ``graphviz-pure`` port the project depends on),
renders it to PNG next to it. The pictures are auxiliary: a renderer that cannot be started,
fails or hangs leaves no PNG and one ``UserWarning`` line naming it and its failure, and the run
goes on with the ``.dot`` file (``elastic-hinf simulate`` and ``reproduce`` still finish, exit 0).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import warnings
from pathlib import Path

RENDER_TIMEOUT_S = 120.0
"""Longest a renderer may take for one picture, s (``dot`` draws a closed loop in well under 1 s)."""


def graphviz_executable() -> str | None:
    """Graphviz's ``dot``, else the ``graphviz-pure`` port installed with the project (a pip
    dependency, so a fresh machine renders the pictures without system packages)."""
    import sys
    from pathlib import Path as _P

    local = _P(sys.executable).with_name("graphviz-pure")
    return shutil.which("dot") or shutil.which("graphviz-pure") or (str(local) if local.exists() else None)


_SYSTEM_ID = re.compile(r"(?<![\w])(s|cluster|clusters|_)(\d+)"
                        r"(?=in\b|out\b|diagram\b|subsystems\b|[\s:;\[{]|$)", re.MULTILINE)


def canonical_dot(text: str) -> str:
    """``text`` with Drake's system ids numbered 0, 1, ... in their order and every run of
    consecutive edge lines (``a -> b``) sorted.

    Drake names each system's nodes and clusters by the system's id, a count of the systems built
    so far in the process (``digraph _714``, ``s694:y0:e -> s704:u0:w``): the same diagram built after
    other work (in a worker process, or after other diagrams) would get other numbers. Drake also
    lists a diagram's edges in an order that changes from process to process (measured: 3 of the
    17 edges of the inversion-based loop moved). Either way the files would differ between
    identical runs."""
    ids = sorted({int(m.group(2)) for m in _SYSTEM_ID.finditer(text)})
    number = {i: str(k) for k, i in enumerate(ids)}
    text = _SYSTEM_ID.sub(lambda m: m.group(1) + number[int(m.group(2))], text)
    out, run = [], []
    for line in text.splitlines():
        if " -> " in line:
            run.append(line)
            continue
        out += sorted(run)
        run = []
        out.append(line)
    out += sorted(run)
    return "\n".join(out) + ("\n" if text.endswith("\n") else "")


def write_diagram_graphviz(diagram, path, max_depth: int = 1, render: bool = True) -> dict:
    """Write ``diagram``'s Graphviz source to ``path`` (suffix ``.dot``).

    Parameters
    ----------
    diagram : pydrake.systems.framework.Diagram
    path : str or Path
        Output file; its suffix is replaced by ``.dot``.
    max_depth : int
        Sub-diagram expansion depth (>= 0) passed to ``GetGraphvizString``.
    render : bool
        Also render ``.png`` when ``dot`` exists.

    Returns
    -------
    dict
        ``{"dot": Path, "png": Path or None}``; no PNG (and a warning) when the renderer fails.
    """
    if not isinstance(max_depth, int) or max_depth < 0:
        raise ValueError(f"max_depth must be an integer >= 0, got {max_depth!r}")
    dot_path = Path(path).with_suffix(".dot").resolve()  # absolute: a name like "-Tfoo" is no option
    dot_path.parent.mkdir(parents=True, exist_ok=True)
    dot_path.write_text(canonical_dot(diagram.GetGraphvizString(max_depth=max_depth)))
    exe = graphviz_executable()
    png = _render_png(exe, dot_path) if render and exe is not None else None
    return {"dot": dot_path, "png": png}


def _render_png(exe: str, dot_path: Path) -> Path | None:
    """``dot_path`` drawn by the renderer ``exe`` as the PNG beside it; None, with a warning naming
    the renderer and its failure, when it cannot be started, fails or takes more than
    :data:`RENDER_TIMEOUT_S` (its partial PNG removed)."""
    png = dot_path.with_suffix(".png")
    try:
        subprocess.run([exe, "-Tpng", str(dot_path), "-o", str(png)], check=True, capture_output=True,
                       timeout=RENDER_TIMEOUT_S)
    except (OSError, subprocess.SubprocessError) as err:
        png.unlink(missing_ok=True)
        warnings.warn(f"the Graphviz renderer {exe} failed ({_failure(err)}): no PNG picture of the "
                      "diagrams, their .dot sources are written", UserWarning, stacklevel=1)
        return None
    return png


def _failure(err: BaseException) -> str:
    """What went wrong with a renderer's run, on one line: its exit status and the last line it
    wrote to standard error, the time it ran out of, or the operating system's reason."""
    if isinstance(err, subprocess.CalledProcessError):
        said = (err.stderr or b"").decode("utf-8", "replace").strip().splitlines()
        return f"exit status {err.returncode}" + (f": {' '.join(said[-1].split())[:200]}" if said else "")
    if isinstance(err, subprocess.TimeoutExpired):
        return f"no picture after {err.timeout:g} s"
    return getattr(err, "strerror", None) or str(err) or type(err).__name__
