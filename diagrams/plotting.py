"""The one matplotlib set-up of the package: the non-interactive Agg backend, figure saving and
the labels of a grid of frequency responses.

Every figure module imports ``plt`` from here, so the backend is chosen once, before pyplot is
first imported, whichever module a script imports first.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

DPI = 120
"""Resolution of every saved figure (dots per inch)."""


def save_figure(fig, path=None):
    """Save ``fig`` to ``path`` (PNG at :data:`DPI`) and close it; without a path, return it open."""
    if path is not None:
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
    return fig


def label_grid(axes, title, xlabel: str, ylabel: str) -> None:
    """Label an n x n grid of frequency-response axes (row i: output i, column j: input j): the
    title ``title(i, j)`` and a log-scale grid on each, ``xlabel`` under the last row, ``ylabel``
    beside the first column."""
    n = len(axes)
    for i in range(n):
        for j in range(n):
            ax = axes[i][j]
            ax.set_title(title(i, j))
            ax.grid(True, which="both", alpha=0.3)
            if i == n - 1:
                ax.set_xlabel(xlabel)
            if j == 0:
                ax.set_ylabel(ylabel)


__all__ = ["DPI", "label_grid", "plt", "save_figure"]
