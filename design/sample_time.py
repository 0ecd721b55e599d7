"""The sample time Ts (s) as design/ takes it: one validator, naming the argument.

Every place in design/ that takes a sample time checks it with :func:`check_period` (the
controller file's and the data manifest's ``sample_time``, ``IdentifiedModel``'s,
``PreviewLaw``'s, ``DesignConfig``'s, the discretizations of :mod:`design.control.discretize`, a
cross term's Tustin) and so does diagrams/ for the scenario's, so each refuses the same values
with the same message, ``NAME must be a finite number > 0 s, got VALUE``, the caller's file or
field in ``NAME``. A bool is refused (JSON ``true`` equals 1 in Python), as are a string,
NaN, an infinity and a value <= 0; an int is accepted.

Layering: systems/ and design/ never import each other, so systems/ has its own validator of the
same rule, ``systems.discrete_lti.check_period`` (which raises ``TypeError`` for a non-number, as
the Drake systems always have); this one raises ``ValueError`` for every bad value, as design/'s
file loaders do.
"""

from __future__ import annotations

import math
import numbers


def check_period(name: str, value) -> float:
    """``value`` as a sample time in s: a real number (not a bool), finite and > 0.

    ``ValueError`` ``"NAME must be a finite number > 0 s, got VALUE"`` otherwise.
    """
    if (isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value)
            or value <= 0):
        raise ValueError(f"{name} must be a finite number > 0 s, got {value!r}")
    return float(value)
