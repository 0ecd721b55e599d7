"""The one matplotlib set-up of the package: the non-interactive Agg backend and figure saving.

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


__all__ = ["DPI", "plt", "save_figure"]
