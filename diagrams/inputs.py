"""Input files of the commands: a file that is missing, a folder, binary or not UTF-8 text is
refused with one message naming the option and the file, before a loader sees it.

:func:`load_input` runs a loader (``ArmParameters.load``, ``DesignSpec.load``, ...) on a checked
file and puts the option and the file in front of a loader's message that does not name the file
(``--spec spec.json: design spec: crossover_hz must be finite, got nan``); :func:`load_json` reads
a JSON input that no loader reads (``--config``) with :mod:`design.json_file`, the home of reading
the package's JSON files. The command-line counterpart of :mod:`diagrams.outputs`.
"""

from __future__ import annotations

import stat
from pathlib import Path

from design.json_file import MAX_JSON_BYTES, read_json

MAX_INPUT_BYTES = MAX_JSON_BYTES
"""Largest input file read (bytes): the JSON readers' limit (a model file of the default campaign
is ~1 MB)."""


def _where(path, option: str | None) -> str:
    return f"{option} {path}" if option else str(path)


def check_input_file(path, option: str | None = None) -> Path:
    """``path`` as a Path; ``ValueError`` ("OPTION FILE: ...") if it does not exist, is a folder,
    a device or a socket (``/dev/zero`` would be read until memory runs out), is larger than
    :data:`MAX_INPUT_BYTES`, or holds a NUL byte or is not UTF-8: "not a text/JSON file". A pipe
    (``--arm <(...)``) is let through unread, so its loader still gets the content."""
    path = Path(path)
    where = _where(path, option)
    if not path.exists():
        raise ValueError(f"{where}: file not found")
    if path.is_dir():
        raise ValueError(f"{where}: is a folder, expected a file")
    if not path.is_file():
        if stat.S_ISFIFO(path.stat().st_mode):
            return path
        raise ValueError(f"{where}: is not a regular file (a device or socket)")
    try:
        with path.open("rb") as fh:
            data = fh.read(MAX_INPUT_BYTES + 1)
    except OSError as err:
        raise ValueError(f"{where}: cannot be read ({err.strerror or err})") from None
    if len(data) > MAX_INPUT_BYTES:
        raise ValueError(f"{where}: larger than {MAX_INPUT_BYTES // 2**20} MiB; not an input file of "
                         "this command")
    if b"\x00" in data:
        raise ValueError(f"{where}: not a text/JSON file (it holds NUL bytes: a binary file?)")
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ValueError(f"{where}: not a text/JSON file (byte 0x{data[err.start]:02x} at offset "
                         f"{err.start} is not UTF-8)") from None
    return path


def load_input(loader, path, option: str | None = None):
    """``loader(path)`` on a file :func:`check_input_file` accepts; a ``ValueError`` /
    ``TypeError`` / ``OSError`` of the loader becomes one ``ValueError`` that names the option and
    the file (once)."""
    path = check_input_file(path, option)
    where = _where(path, option)
    try:
        return loader(path)
    except UnicodeDecodeError as err:  # a pipe that is not UTF-8 (a regular file was checked)
        raise ValueError(f"{where}: not a text/JSON file ({err.reason})") from err
    except (ValueError, TypeError) as err:
        text = str(err)
        raise ValueError(text if str(path) in text else f"{where}: {text}") from err
    except OSError as err:
        raise ValueError(f"{where}: cannot be read ({err.strerror or err})") from err


def load_json(path, option: str | None = None):
    """The JSON document of the input file ``path`` (:func:`check_input_file`, then
    :func:`design.json_file.read_json`); its messages name the option and the file
    (``--config c.json: not valid JSON (...)``)."""
    return load_input(lambda p: read_json(p, where=_where(p, option)), path, option)
