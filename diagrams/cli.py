"""The ``elastic-hinf`` command line.

Each sub-command lives in its own module of :mod:`diagrams.commands` and defines
``register(subparsers)``, which adds its parser and sets ``func`` (called with the parsed
arguments, returning an exit code). Modules are discovered, so adding a command touches no other
file.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import pkgutil
import signal
import sys
import threading
import warnings

import diagrams.commands


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (the option and the problem), like every other
    refused input, instead of the usage block and the error."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} ({self.prog} --help lists the options)\n")


def _version() -> str:
    """The installed distribution's version (pyproject.toml's), or a statement that it is not
    installed (the package run from a source tree on PYTHONPATH)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("elastic-hinf")
    except PackageNotFoundError:
        return "(version unknown: not installed; pip install -e . records it)"


def build_parser() -> argparse.ArgumentParser:
    """Parser with every sub-command of :mod:`diagrams.commands`."""
    parser = _Parser(
        prog="elastic-hinf",
        description="Identification and preview H-infinity control of elastic-joint arms.",
    )
    parser.add_argument("--version", action="version", version=f"elastic-hinf {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    for info in sorted(pkgutil.iter_modules(diagrams.commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"diagrams.commands.{info.name}")
        module.register(sub)
    return parser


EXIT_INTERNAL_ERROR = 1
"""Exit status of an error the command did not foresee (a bug): one line names it; with the
environment variable ``ELASTIC_HINF_TRACEBACK=1`` the traceback is shown instead."""

EXIT_BAD_INPUT = 2
"""Exit status of a refused input: a bad option, file, field or value, or a path that cannot be
read or written (the message names it)."""

EXIT_RUN_FAILED = 4
"""Exit status of a run that failed on valid input: a simulation diverged, an identification
experiment failed, the fitted model of ``identify`` does not reproduce the measured FRF within its
variance, a replayed controller diverged, the preview H_ff could not be synthesized on
the H_fb the structured search found, or memory ran out (the message names the experiment, time
and state, or the search's outcome). ``elastic-hinf design`` uses 3 for missed spec targets
(:mod:`diagrams.commands.design`)."""

FLOATING_POINT_WARNINGS = ("overflow encountered", "invalid value encountered", "divide by zero encountered")
"""numpy's RuntimeWarnings of a computation that left the finite numbers. A diverging run prints
them before its one-line error (``experiment`` on an arm with a stiffness of 1e300: six lines of
``rigid_body.py:149: RuntimeWarning: overflow encountered in multiply``); the worker processes of
a command ignore them (the divergence itself is reported), the main process shows them only when
the command succeeds."""


def _one_line(err: BaseException) -> str:
    """The message of ``err`` on one line (numpy prints long state vectors over several)."""
    if isinstance(err, OSError) and err.strerror and err.filename:
        return f"{err.filename}: {err.strerror}"
    return " ".join(str(err).split()) or type(err).__name__


EXIT_INTERRUPTED = 128 + signal.SIGINT
"""Exit status after Ctrl-C (SIGINT, 130): the run stops, its worker processes first, no output
written (the staging files and folders removed), one line."""

EXIT_TERMINATED = 128 + signal.SIGTERM
"""Exit status after a SIGTERM (143): the run stops as after Ctrl-C (130), no output written."""


class _Terminated(BaseException):
    """Raised in the main thread by SIGTERM, so every staging ``finally`` runs (as for Ctrl-C)."""


def _stop_workers() -> None:
    # a second signal must not interrupt the clean-up (the staging folders' finally blocks, the one
    # line): both are ignored from now on, until main restores the handlers it replaced
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    # the worker processes first: a pool's shutdown would otherwise wait for their running jobs
    # (~30 s of an identification batch, measured), the staging folder still on disk; the workers
    # ignore SIGINT (diagrams.parallel), so Ctrl-C stops them here too
    import multiprocessing

    for child in multiprocessing.active_children():
        child.terminate()


def _raise_terminated(signum, frame):
    _stop_workers()
    raise _Terminated


def _raise_interrupted(signum, frame):
    _stop_workers()
    raise KeyboardInterrupt


def _on_signals():
    """Install :func:`_raise_interrupted` for SIGINT and :func:`_raise_terminated` for SIGTERM in
    the main thread; returns the handlers they replaced (None where signals cannot be set: another
    thread)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return (signal.signal(signal.SIGINT, _raise_interrupted),
            signal.signal(signal.SIGTERM, _raise_terminated))


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script: one line on standard error and a documented exit status
    (:data:`EXIT_BAD_INPUT`, :data:`EXIT_RUN_FAILED`, :data:`EXIT_INTERNAL_ERROR`) instead of a
    traceback. Warnings raised while a command runs, in this process or in its worker processes
    (:mod:`diagrams.parallel`), are shown after it succeeds, one line each, and dropped when it
    fails (the one line says what failed). SIGINT and SIGTERM are handled from the first line, before
    any heavy import (pydrake, scipy): exit 130 / 143 with one line whenever the signal lands."""
    previous = _on_signals()
    words = [a for a in (sys.argv[1:] if argv is None else argv) if not str(a).startswith("-")]
    who = f"elastic-hinf {words[0]}" if words else "elastic-hinf"
    try:
        return _main(argv)
    except (KeyboardInterrupt, _Terminated, ImportError) as err:
        signalled = _signal_of(err)
        if signalled is None:
            raise
        if signalled is KeyboardInterrupt:
            print(f"{who}: interrupted (no output was written or replaced)", file=sys.stderr)
            status = EXIT_INTERRUPTED
        else:
            print(f"{who}: terminated (no output was written or replaced)", file=sys.stderr)
            status = EXIT_TERMINATED
    finally:
        if previous is not None:
            for signum, handler in zip((signal.SIGINT, signal.SIGTERM), previous, strict=True):
                signal.signal(signum, handler)
    if argv is None:  # the process's entry point (the console script, python -m diagrams.cli)
        _exit_now(status)
    return status


def _signal_of(err: BaseException):
    """KeyboardInterrupt or _Terminated when ``err`` is one, or is caused by one: a signal that
    lands while a C extension initializes (scipy's HiGHS module, measured) surfaces as that
    module's ``ImportError: initialization failed`` raised from the handler's exception; None
    for any other error."""
    seen = 0
    while err is not None and seen < 32:
        if isinstance(err, _Terminated):
            return _Terminated
        if isinstance(err, KeyboardInterrupt):
            return KeyboardInterrupt
        err = err.__cause__ or err.__context__
        seen += 1
    return None


def _exit_now(status: int) -> None:
    """End the process with ``status`` at once, after the command's clean-up ran: the interpreter's
    own exit would wait for a thread still running a job of the stopped run (a campaign batch
    simulated here meanwhile: 2-7 s measured) and, after a Ctrl-C that landed in a C extension's
    embedded Python code (pybind11's eval during the pydrake import), kill itself with SIGINT
    (exit -2 instead of 130; 1 start-up in 7 measured). multiprocessing's own exit clean-up runs
    first (the stopped workers joined, their queues' semaphores released: skipped, the resource
    tracker warned of "5 leaked semaphore objects" on standard error)."""
    if "multiprocessing" in sys.modules:
        import multiprocessing.util

        with contextlib.suppress(Exception):
            multiprocessing.util._exit_function()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


def _main(argv) -> int:
    """:func:`main` once its signal handlers are installed."""
    from design.control.structured_feedback import PreviewSynthesisError
    from design.identification.checks import FitResidualError
    from diagrams.identification.experiments import CampaignError
    from diagrams.loops.closed_loop import SimulationDivergedError
    from diagrams.replay import ReplayDivergedError

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as done:  # --help, or a refused option (one line printed by _Parser.error)
        return int(done.code or 0)
    who = f"elastic-hinf {args.command}"
    saved = os.environ.get("PYTHONWARNINGS")
    os.environ["PYTHONWARNINGS"] = ",".join(([saved] if saved else [])
                                            + [f"ignore:{m}:RuntimeWarning" for m in FLOATING_POINT_WARNINGS])
    try:
        with warnings.catch_warnings(record=True) as caught:
            status = int(args.func(args) or 0)
        for w in caught:  # one line each ("FILE:LINE: Category: message"), without the source line
            warnings.showwarning(w.message, w.category, w.filename, w.lineno, w.file, "")
        return status
    except (ValueError, TypeError, OSError) as err:
        print(f"{who}: error: {_one_line(err)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (SimulationDivergedError, CampaignError, ReplayDivergedError, PreviewSynthesisError,
            FitResidualError, MemoryError) as err:
        print(f"{who}: failed: {type(err).__name__}: {_one_line(err)}", file=sys.stderr)
        return EXIT_RUN_FAILED
    except Exception as err:
        if os.environ.get("ELASTIC_HINF_TRACEBACK"):
            raise
        print(f"{who}: internal error (a bug; ELASTIC_HINF_TRACEBACK=1 shows the traceback): "
              f"{type(err).__name__}: {_one_line(err)}", file=sys.stderr)
        return EXIT_INTERNAL_ERROR
    finally:
        if saved is None:
            os.environ.pop("PYTHONWARNINGS", None)
        else:
            os.environ["PYTHONWARNINGS"] = saved


if __name__ == "__main__":
    sys.exit(main())
