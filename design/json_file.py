"""Reading the package's JSON files and checking their format and version: one home.

Every loader of a JSON file in design/ and diagrams/ reads it with :func:`read_json`, so every
such file is refused the same way and named in the message: ``FILE: not valid JSON (...)`` and
``FILE: not a text/JSON file (not UTF-8)``. A file of the ``{"format": ..., "version": ...}``
kind checks its header with :func:`check_format` ("unknown format/version", the model file, a data
folder's manifest) or, where its message has another form (the controller file, the scenario),
with :func:`known_version`, the rule that a version is a whole number of the listed ones and
never a bool (JSON ``true`` equals 1 in Python).

Layering (why this is the home and the only other one is systems/arm_parameters.py): design/ is
pure numpy / python-control and diagrams/ imports it, so the loaders of both layers use this
module (``IdentifiedModel.load``, ``read_manifest``, ``load_controllers``, ``DesignConfig.load``,
``DesignSpec.load``, ``Scenario.load``, the command's ``--config`` through :func:`diagrams.inputs.load_json`).
systems/ and design/ never import each other, so ``ArmParameters.load`` (the one JSON file
systems/ reads) keeps its own reading with the same messages. The checks of a command's input
file before any loader runs (a folder, a device, size, NUL bytes, the option's name in front) are
:mod:`diagrams.inputs`'.
"""

from __future__ import annotations

import json
from pathlib import Path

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
        The file is not valid JSON (``invalid``) or not UTF-8 text
        (``"WHERE: not a text/JSON file (not UTF-8)"``).
    OSError
        The file cannot be read.
    """
    path = Path(path)
    where = str(path) if where is None else where
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(invalid.format(where=where, err=err)) from err
    except UnicodeDecodeError:
        raise ValueError(f"{where}: not a text/JSON file (not UTF-8)") from None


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
