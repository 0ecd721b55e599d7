"""Reading the package's JSON files and checking their format and version: one home.

Every loader of a JSON file in design/ and diagrams/ reads it with :func:`read_json`, so every
such file is refused the same way and named in the message: ``FILE: not valid JSON (...)`` and
``FILE: not a text/JSON file (not UTF-8)``. A file of the ``{"format": ..., "version": ...}``
kind checks its header with :func:`check_format` ("unknown format/version", the model file, a data
folder's manifest) or, where its message has another form (the controller file, the scenario),
with :func:`known_version`, the rule that a version is a whole number of the listed ones and
never a bool (JSON ``true`` equals 1 in Python). A file larger than :data:`MAX_JSON_BYTES` or
nested deeper than :data:`MAX_JSON_DEPTH` is refused in one line (``FILE: arrays/objects nested
100000 deep, more than the 64 ...``) before it is parsed.

Layering (why this is the home and the only other one is systems/arm_parameters.py): design/ is
pure numpy / python-control and diagrams/ imports it, so the loaders of both layers use this
module (``IdentifiedModel.load``, ``read_manifest``, ``load_controllers``, ``DesignConfig.load``,
``DesignSpec.load``, ``Scenario.load``, the command's ``--config`` through :func:`diagrams.inputs.load_json`).
systems/ and design/ never import each other, so ``ArmParameters.load`` (the one JSON file
systems/ reads) keeps its own reading with the same messages and the same two limits. The
checks of a command's input file before any loader runs (a folder, a device, size, NUL bytes,
the option's name in front) are :mod:`diagrams.inputs`'.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

MAX_JSON_BYTES = 256 * 2**20
"""Largest JSON file read, bytes: a model file of the default campaign is ~1 MB, the largest file
the package writes."""

MAX_JSON_DEPTH = 64
"""Deepest nesting of arrays and objects read: the package's files nest 6 deep at most (the
scenario and the controller file; a model file 5, a data folder's manifest 4); 100000 deep gave
Python's RecursionError (exit 1)."""

_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')


def json_depth(text: str) -> int:
    """The deepest nesting of ``[`` / ``{`` in the JSON text ``text`` (strings left out)."""
    b = np.frombuffer(_STRING.sub("", text).encode("utf-8"), dtype=np.uint8)
    step = (b == ord("[")).astype(np.int64) + (b == ord("{")) - (b == ord("]")) - (b == ord("}"))
    return int(np.cumsum(step).max(initial=0))


def _too_large(where: str) -> ValueError:
    return ValueError(f"{where}: larger than {MAX_JSON_BYTES // 2**20} MiB; not a JSON file of this package")


def parse_json(text: str, where: str, invalid: str | None = None):
    """The JSON document of ``text``, refused (``ValueError`` ``"WHERE: ..."``) beyond
    :data:`MAX_JSON_BYTES` or :data:`MAX_JSON_DEPTH`, or when not valid JSON (``invalid``,
    default :data:`INVALID_JSON`)."""
    if len(text) > MAX_JSON_BYTES:
        raise _too_large(where)
    depth = json_depth(text)
    if depth > MAX_JSON_DEPTH:
        raise ValueError(f"{where}: arrays/objects nested {depth} deep, more than the {MAX_JSON_DEPTH} a "
                         "JSON file of this package may have")
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise ValueError((INVALID_JSON if invalid is None else invalid).format(where=where, err=err)) from err
    except RecursionError:  # pragma: no cover - the depth is checked first
        raise ValueError(f"{where}: nested too deep to be read") from None

INVALID_JSON = "{where}: not valid JSON ({err})"
"""The message of a file that is not valid JSON, a ``str.format`` template of ``where`` (the
file's name) and ``err`` (the ``json.JSONDecodeError``)."""


def read_json(path, where: str | None = None, invalid: str = INVALID_JSON):
    """The JSON document of the text file ``path``.

    Parameters
    ----------
    path : str or Path
        The file.
    where : str, optional
        The file's name in the messages (default ``str(Path(path))``; a command passes
        ``"--option FILE"``).
    invalid : str
        The message of invalid JSON (:data:`INVALID_JSON`); a data folder's manifest puts the line
        first (``"{where}: line {err.lineno}: not valid JSON ({err.msg})"``) as its CSV files'
        messages do, the scenario file keeps ``"{where}: not valid JSON: {err}"``.

    Returns
    -------
    object
        The parsed document (a caller checks that it is an object).

    Raises
    ------
    ValueError
        The file is not valid JSON (``invalid``), not UTF-8 text
        (``"WHERE: not a text/JSON file (not UTF-8)"``), larger than :data:`MAX_JSON_BYTES` or
        nested deeper than :data:`MAX_JSON_DEPTH` (:func:`parse_json`).
    OSError
        The file cannot be read.
    """
    path = Path(path)
    where = str(path) if where is None else where
    if path.is_file() and path.stat().st_size > MAX_JSON_BYTES:
        raise _too_large(where)
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise ValueError(f"{where}: not a text/JSON file (not UTF-8)") from None
    return parse_json(text, where, invalid)


def known_version(version, versions) -> bool:
    """Whether ``version`` (a file's ``"version"`` value) is one of ``versions``; a bool never is."""
    return not isinstance(version, bool) and version in versions


def check_format(doc: dict, where: str, fmt: str, versions: tuple, expected: str | None = None) -> int:
    """``doc["version"]`` if ``doc["format"]`` is ``fmt`` and the version one of ``versions``.

    ``ValueError`` ``"WHERE: unknown format/version F/V, expected FMT/EXPECTED"`` otherwise;
    ``expected`` defaults to the newest of ``versions``.
    """
    version = doc.get("version")
    if doc.get("format") != fmt or not known_version(version, versions):
        expected = str(max(versions)) if expected is None else expected
        raise ValueError(f"{where}: unknown format/version {doc.get('format')!r}/{version!r}, "
                         f"expected {fmt!r}/{expected}")
    return version
