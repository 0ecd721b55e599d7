"""A progress bar for the structured H_fb search, the ``progress`` of
:func:`design.control.structured_feedback.design_structured_controllers`.

The search has no known end (it stops at the first candidate that meets every goal), so the bar
counts candidates and shows the stage (``joint 1``, ``MIMO``, ``preview H_ff``) as its postfix.
It is on standard error, by default only when that is a terminal, and it changes no result.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager


class SearchBar:
    """``SearchBar(description)(stage, evaluations)``: a tqdm bar at ``evaluations`` candidates,
    ``stage`` as its postfix."""

    def __init__(self, description: str = "structured H_fb search"):
        from tqdm import tqdm

        self._bar = tqdm(desc=description, unit=" candidates", file=sys.stderr)
        self._stage = None

    @property
    def count(self) -> int:
        """The candidates shown."""
        return self._bar.n

    def __call__(self, stage: str, evaluations: int) -> None:
        if stage != self._stage:
            self._stage = stage
            self._bar.set_postfix_str(stage, refresh=False)
        self._bar.update(int(evaluations) - self._bar.n)

    def close(self) -> None:
        self._bar.close()


@contextmanager
def search_progress(show: bool | None = None, description: str = "structured H_fb search"):
    """A :class:`SearchBar` for the block, closed after it, or None when ``show`` is False (None:
    only when standard error is a terminal)."""
    if not (sys.stderr.isatty() if show is None else show):
        yield None
        return
    bar = SearchBar(description)
    try:
        yield bar
    finally:
        bar.close()
