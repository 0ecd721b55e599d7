"""Safe outputs of the commands: nothing replaced without ``--force``, never an input, and no file
that looks complete after a failed run.

- :func:`check_output_file` / :func:`check_output_folder` run before any work: an output that is
  one of the command's inputs (or a folder that holds one) is refused; an existing output file or
  a non-empty output folder is refused unless ``force``.
- :func:`staged_file` writes a file under a temporary name in the same folder and renames it into
  place when the block ends without an error (``os.replace``: atomic on one file system); on an
  error the temporary file is deleted and an old file of that name is left as it was.
- :func:`staged_folder` does the same for a folder: the command writes into a sibling staging
  folder; on success every file is moved into the output folder (the names of ``last``, e.g. the
  manifest, at the end), and the files an earlier run of a command recorded in
  :data:`RECORD_NAME` that this run did not write are deleted (the stale files it owns; files it
  did not write are never touched). On an error the staging folder is deleted.
- :func:`add_file_command` and :func:`save_file` are the parser and the writing of a command
  that writes one file (``arm``, ``scenario``, ``spec``).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from design.json_file import read_json

RECORD_NAME = ".elastic-hinf-outputs.json"
"""File, in an output folder, listing the files (relative paths) the last run wrote there."""


def add_force_option(parser) -> None:
    """``--force`` on a command's parser."""
    parser.add_argument("--force", action="store_true",
                        help="replace existing outputs (a folder's stale files of an earlier run are "
                             "deleted; other files are left alone)")


def add_file_command(sub, name: str, help: str, out_help: str):
    """The parser of a sub-command that writes one file: a required ``--out`` (``out_help``) and
    ``--force``; the command adds its own options and ``set_defaults``."""
    p = sub.add_parser(name, help=help)
    p.add_argument("--out", required=True, type=Path, help=out_help)
    add_force_option(p)
    return p


def save_file(path, save, what: str, force: bool = False) -> None:
    """``save(tmp)`` into a :func:`staged_file` of ``path``, once :func:`check_output_file` (no
    inputs) accepts it; then print "wrote ``what`` to ``path``"."""
    check_output_file(path, force=force)
    with staged_file(path) as tmp:
        save(tmp)
    print(f"wrote {what} to {path}")


def _resolved(p) -> Path:
    return Path(p).expanduser().resolve()


def _inputs(inputs) -> list[Path]:
    return [_resolved(i) for i in inputs if i is not None]


def _check_writable(path: Path, folder: Path, option: str) -> None:
    """``ValueError`` naming ``option`` unless files can be created in ``folder`` (made if
    missing): its nearest existing ancestor must be a folder this process can write in. Checked
    by creating and deleting a file there, before the command's work (a read-only or missing
    location once failed after the whole design, naming a temporary file)."""
    folder = Path(os.path.abspath(folder))
    existing = next(p for p in (folder, *folder.parents) if os.path.lexists(p))
    if not existing.is_dir():
        raise ValueError(f"{option} {path}: {existing} is a file, not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".elastic-hinf-write-test.", dir=existing)
    except OSError as err:
        raise ValueError(f"{option} {path}: cannot write in {existing} ({err.strerror or err})") from None
    os.close(fd)
    os.unlink(probe)


def check_output_file(path, inputs=(), force: bool = False, option: str = "--out") -> Path:
    """``path`` as a Path; ``ValueError`` naming ``option`` if it is a symbolic link, an input, a
    folder, an existing file without ``force``, something else than a regular file (a device such
    as /dev/null, a pipe: never replaced), or in a place this process cannot write in.

    A symbolic link is refused, even with ``force``: the file is renamed into place, which would
    replace the link itself, not write to what it names (``arm --out /dev/stdout --force``, a
    link to /proc/self/fd/1, replaced /dev/stdout by a regular file; the check of the link's
    target could not see the pipe behind that /proc link)."""
    path = Path(path)
    if os.path.islink(path):
        raise ValueError(f"{option} {path} is a symbolic link (to {os.readlink(path)}); name the file itself")
    target = _resolved(path)
    if target in _inputs(inputs):
        raise ValueError(f"{option} {path} is one of this command's inputs; write to another file")
    if target.is_dir():
        raise ValueError(f"{option} {path} is a folder; give a file name")
    if target.exists() and not target.is_file():
        raise ValueError(f"{option} {path} is not a regular file (a device, pipe or socket); name a file")
    if target.exists() and not force:
        raise ValueError(f"{option} {path} exists; --force replaces it")
    _check_writable(path, path.parent, option)
    return path


def check_output_folder(path, inputs=(), force: bool = False, option: str = "--out") -> Path:
    """``path`` as a Path; ``ValueError`` naming ``option`` if it is a file, if it is or holds an
    input, or if it is a non-empty folder without ``force``."""
    path = Path(path)
    target = _resolved(path)
    if os.path.islink(path) and not target.is_dir():
        raise ValueError(f"{option} {path} is a symbolic link to {os.readlink(path)}, not to a folder; "
                         "name the folder itself")
    if target.exists() and not target.is_dir():
        raise ValueError(f"{option} {path} is a file; give a folder")
    for i in _inputs(inputs):
        if i == target or target in i.parents:
            raise ValueError(f"{option} {path} holds the input {i}; write to another folder")
    if target.is_dir() and any(target.iterdir()) and not force:
        raise ValueError(f"{option} {path} is not empty; --force replaces the files this command writes")
    _check_writable(path, target.parent, option)  # the staging folder is made next to it
    if target.is_dir():
        _check_writable(path, target, option)
    return path


def _default_mode(path: Path) -> int:
    """Permission bits of a new file at ``path``: those of the file it replaces, else 0o666 less
    the umask (``mkstemp`` makes its file 0o600)."""
    try:
        return path.stat().st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


@contextmanager
def staged_file(path):
    """Yield a temporary path next to ``path``; rename it to ``path`` when the block succeeds. An
    ``OSError`` of the writing that names no file (a full disk: ``[Errno 28] No space left on
    device``) is raised again naming ``path`` (:func:`_naming`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        with _naming(path):
            yield tmp
            os.chmod(tmp, _default_mode(path))
            os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


@contextmanager
def _naming(path: Path):
    """Raise an ``OSError`` without a file name (``write`` and ``close`` name none) again as one
    naming the output ``path``, its own message kept: ``PATH: No space left on device (nothing was
    written or replaced)``."""
    try:
        yield
    except OSError as err:
        if err.filename is not None:
            raise
        raise OSError(err.errno, f"{err.strerror or err} (while writing; nothing was written or replaced)",
                      str(path)) from err


def _record(folder: Path) -> list[str]:
    try:
        names = read_json(folder / RECORD_NAME)
    except (OSError, ValueError):
        return []
    return [n for n in names if isinstance(n, str)] if isinstance(names, list) else []


def _inside(folder: Path, rel: str) -> Path | None:
    p = (folder / rel).resolve()
    return p if folder.resolve() in p.parents else None


@contextmanager
def staged_folder(path, last=()):
    """Yield a staging folder for the output folder ``path`` (module docstring).

    ``last`` are file names (relative to the folder) moved in after every other file, e.g. a
    manifest that says the data are complete. A symbolic link to a folder is staged next to the
    folder it names (the files are renamed, which works within one file system only).
    """
    path = _resolved(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent))
    try:
        with _naming(path):
            yield stage
        written = sorted(str(p.relative_to(stage)) for p in stage.rglob("*") if p.is_file() or p.is_symlink())
        written = [w for w in written if w not in last] + [w for w in written if w in last]
        old = _record(path)
        path.mkdir(parents=True, exist_ok=True)
        for rel in written:
            dest = path / rel
            dest.parent.mkdir(parents=True, exist_ok=True)
            os.replace(stage / rel, dest)
        emptied = set()
        for rel in sorted(set(old) - set(written)):
            p = _inside(path, rel)
            if p is not None and p.is_file():
                p.unlink()
                emptied.update(d for d in p.parents if path.resolve() in d.parents)
        for d in sorted(emptied, key=lambda p: -len(p.parts)):  # sub-folders the stale files leave empty
            if d.is_dir() and not any(d.iterdir()):
                d.rmdir()
        with staged_file(path / RECORD_NAME) as tmp:
            tmp.write_text(json.dumps(written, indent=0))
    finally:
        shutil.rmtree(stage, ignore_errors=True)
