"""Outputs of the commands: never an input, never replaced without --force, never half-written.

Every case below failed before the outputs had one home (diagrams.outputs): ``identify --out
DATA/manifest.json`` and ``design --out MODEL.json`` destroyed their own inputs, ``experiment``
over an old folder left its stale CSVs for ``identify`` to mix in, and a failed run left files
that looked complete.
"""

import json

import pytest

from diagrams.cli import EXIT_BAD_INPUT, main
from diagrams.outputs import RECORD_NAME, check_output_file, check_output_folder, staged_file, staged_folder

# (command line with {d} for the work folder, message the one-line error must contain); each is
# refused before any work, so the inputs need not be valid files
REFUSED = [
    (["identify", "{d}/data", "--out", "{d}/data/manifest.json"], "is one of this command's inputs"),
    (["identify", "{d}/data", "--out", "{d}/data/c0_j0_r0.csv"], "is one of this command's inputs"),
    (["design", "{d}/model.json", "--out", "{d}/model.json"], "is one of this command's inputs"),
    (["design", "{d}/model.json", "--out", "{d}/design.json", "--spec", "{d}/design_margins.csv"],
     "is one of this command's inputs"),
    (["design", "{d}/model.json", "--out", "{d}/old.json"], "old.json exists; --force replaces it"),
    (["arm", "--out", "{d}/old.json"], "exists; --force replaces it"),
    (["spec", "--out", "{d}/data"], "is a folder"),
    (["excite", "--out", "{d}/data"], "is not empty; --force"),
    (["experiment", "--out", "{d}/old.json"], "is a file; give a folder"),
    (["simulate", "{d}/data/x.json", "--out", "{d}/data"], "holds the input"),
    (["export", "{d}/data/x.json", "--out", "{d}/data", "--force"], "holds the input"),
    (["replay", "{d}/design.json", "{d}/data/log.csv", "--out", "{d}/data", "--force"], "holds the input"),
    (["reproduce", "--out", "{d}/data"], "is not empty; --force"),
    # every other command that writes: its existing output file or non-empty folder
    (["spec", "--out", "{d}/old.json"], "old.json exists; --force replaces it"),
    (["scenario", "--out", "{d}/old.json"], "old.json exists; --force replaces it"),
    (["identify", "{d}/data", "--out", "{d}/old.json"], "old.json exists; --force replaces it"),
    (["model", "--out", "{d}/data"], "is not empty; --force"),
    (["experiment", "--out", "{d}/data"], "is not empty; --force"),
    (["simulate", "{d}/model.json", "--out", "{d}/data"], "is not empty; --force"),
    (["export", "{d}/model.json", "--out", "{d}/data"], "is not empty; --force"),
    (["replay", "{d}/model.json", "{d}/old.json", "--out", "{d}/data"], "is not empty; --force"),
    (["tradeoff", "{d}/model.json", "--out", "{d}/data"], "is not empty; --force"),
]


@pytest.fixture
def work(tmp_path):
    (tmp_path / "data").mkdir()
    for name in ("manifest.json", "c0_j0_r0.csv", "x.json", "log.csv"):
        (tmp_path / "data" / name).write_text("{}")
    for name in ("model.json", "old.json", "design_margins.csv"):
        (tmp_path / name).write_text("{}")
    return tmp_path


@pytest.mark.parametrize("argv, message", REFUSED, ids=[" ".join(a[:1] + a[-2:]) for a, _ in REFUSED])
def test_outputs_that_would_clobber_are_refused_before_any_work(work, capsys, argv, message):
    before = {p: p.read_bytes() for p in work.rglob("*") if p.is_file()}
    assert main([a.format(d=work) for a in argv]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    after = {p: p.read_bytes() for p in work.rglob("*") if p.is_file()}
    assert after == before  # nothing written, nothing removed


@pytest.mark.parametrize("command", ["excite", "experiment"])
def test_force_replaces_only_the_files_the_command_wrote(tmp_path, capsys, command):
    # experiment over an old folder left its stale CSVs (80 of them), which identify then mixed in
    out = tmp_path / "refs"
    small = ["--period-samples", "256", "--configurations", "nominal", "--periods", "2"]
    if command == "experiment":
        small += ["--workers", "1"]
    assert main([command, "--out", str(out), "--realizations", "3", *small]) == 0
    first = sorted(p.name for p in out.glob("*.csv"))
    assert len(first) == 6  # 2 joints x 3 realizations
    (out / "notes.txt").write_text("mine")
    assert main([command, "--out", str(out), "--realizations", "2", *small]) == EXIT_BAD_INPUT
    assert main([command, "--out", str(out), "--realizations", "2", "--force", *small]) == 0
    second = sorted(p.name for p in out.glob("*.csv"))
    assert second == [n for n in first if "_r2" not in n]  # the stale realization-2 files are gone
    assert (out / "notes.txt").read_text() == "mine"  # not the command's: left alone
    manifest = json.loads((out / "manifest.json").read_text())
    assert sorted(e["file"] for e in manifest["experiments"]) == second
    # excite also documents its folder (README.md) and writes the manifest of the logs
    extra = ["README.md", "manifest_for_logs.json"] if command == "excite" else []
    assert sorted(json.loads((out / RECORD_NAME).read_text())) == sorted(second + ["manifest.json", *extra])
    assert not list(tmp_path.glob(".refs.*"))  # no staging folder left
    capsys.readouterr()


def test_a_failed_run_leaves_the_old_outputs_and_no_partial_files(tmp_path):
    out = tmp_path / "out"
    with staged_folder(out) as stage:
        (stage / "a.csv").write_text("1")
        (stage / "manifest.json").write_text("{}")
    with pytest.raises(RuntimeError, match="boom"), staged_folder(out, last=("manifest.json",)) as stage:
        (stage / "a.csv").write_text("2")
        (stage / "b.csv").write_text("2")
        raise RuntimeError("boom")
    assert sorted(p.name for p in out.iterdir()) == sorted(["a.csv", "manifest.json", RECORD_NAME])
    assert (out / "a.csv").read_text() == "1"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    f = tmp_path / "model.json"
    f.write_text("old")
    with pytest.raises(RuntimeError), staged_file(f) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert f.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["model.json", "out"]


def test_the_manifest_is_moved_in_last(tmp_path, monkeypatch):
    import diagrams.outputs as outputs

    moved = []
    real = outputs.os.replace
    monkeypatch.setattr(outputs.os, "replace", lambda a, b: (moved.append(str(b)), real(a, b)))
    with staged_folder(tmp_path / "d", last=("manifest.json",)) as stage:
        for name in ("manifest.json", "z.csv", "a.csv"):
            (stage / name).write_text("x")
    names = [m.rsplit("/", 1)[-1] for m in moved if RECORD_NAME not in m]
    assert names == ["a.csv", "z.csv", "manifest.json"]


def test_checks_accept_new_paths_and_forced_replacements(tmp_path):
    assert check_output_file(tmp_path / "new.json") == tmp_path / "new.json"
    (tmp_path / "old.json").write_text("x")
    assert check_output_file(tmp_path / "old.json", force=True) == tmp_path / "old.json"
    assert check_output_folder(tmp_path / "new") == tmp_path / "new"
    assert check_output_folder(tmp_path, force=True) == tmp_path


def test_a_link_to_a_folder_is_written_through_and_staged_beside_its_target(tmp_path):
    # the staging folder was made next to the link: on another file system the renames would fail
    (tmp_path / "real").mkdir()
    (tmp_path / "links").mkdir()
    link = tmp_path / "links" / "out"
    link.symlink_to(tmp_path / "real")
    assert check_output_folder(link) == link
    with staged_folder(link) as stage:
        assert stage.parent == tmp_path
        (stage / "a.csv").write_text("1")
    assert link.is_symlink() and (tmp_path / "real" / "a.csv").read_text() == "1"
    assert sorted(p.name for p in (tmp_path / "links").iterdir()) == ["out"]


def test_sigterm_stops_a_run_leaving_no_staging_folder_and_no_worker(tmp_path):
    """SIGTERM during `experiment` (workers running): exit 143 within a few seconds, one line, no
    output and no hidden staging folder left (it was left behind: only Ctrl-C was handled); the
    workers are stopped first (measured 0.47 s to exit; without that the pool's shutdown waited
    ~30 s for their jobs)."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen([sys.executable, "-m", "diagrams.cli", "experiment", "--out", "data",
                             "--configurations", "nominal", "--realizations", "2", "--workers", "2"],
                            cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".data.*.partial")) and time.monotonic() < deadline:
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.1)
    assert list(tmp_path.glob(".data.*.partial")), "the run never staged its output"
    time.sleep(1.0)  # the workers are simulating
    proc.send_signal(signal.SIGTERM)
    # a hang guard, not a speed target: waiting for the workers' jobs took ~30 s
    _, err = proc.communicate(timeout=20)
    assert proc.returncode == 128 + signal.SIGTERM
    assert err.strip().splitlines() == [
        "elastic-hinf experiment: terminated (no output was written or replaced)"]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("signame, delay", [("SIGINT", 0.5), ("SIGINT", 2.0), ("SIGINT", 6.0),
                                            ("SIGTERM", 1.0), ("SIGTERM", 6.0)])
def test_a_signal_at_any_moment_gives_one_line_and_its_exit_status(tmp_path, signame, delay):
    """Ctrl-C (SIGINT to the whole process group, as a terminal sends it) or SIGTERM during
    ``reproduce --quick --workers 2``: at 0.5-2 s its imports (pydrake, scipy), at 6 s its
    campaign on two worker processes and a batch simulated here. Exit 130 / 143, one line, nothing
    left, at once (issue 34: an 11-30-line KeyboardInterrupt traceback during the imports, the
    workers' own tracebacks on the same stderr at 5 s, and a 2-7 s wait for the batch simulated
    here; measured 0.01-0.2 s to exit now)."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen([sys.executable, "-m", "diagrams.cli", "reproduce", "--quick", "--quiet", "--out",
                             "r", "--workers", "2"], cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    time.sleep(delay)
    assert proc.poll() is None, proc.stderr.read()
    os.killpg(proc.pid, getattr(signal, signame))
    _, err = proc.communicate(timeout=20)  # a hang guard
    status, word = (130, "interrupted") if signame == "SIGINT" else (143, "terminated")
    assert proc.returncode == status, err
    assert err.strip().splitlines() == [f"elastic-hinf reproduce: {word} (no output was written or replaced)"]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("signalled, status, word",
                         [("term", 143, "terminated"), ("int", 130, "interrupted")])
def test_a_signal_inside_a_c_extension_import_gives_one_line_issue_34(monkeypatch, capsys, signalled,
                                                                     status, word):
    # measured under OPENBLAS_CORETYPE=Prescott: SIGTERM 1 s into `reproduce --quick` landed while
    # scipy's HiGHS extension initialized, which raised "ImportError: initialization failed" from
    # the handler's exception: a 30-line traceback and exit 1
    import diagrams.cli as cli

    def _main(argv):
        try:
            raise cli._Terminated if signalled == "term" else KeyboardInterrupt
        except (cli._Terminated, KeyboardInterrupt) as err:
            raise ImportError("initialization failed") from err

    monkeypatch.setattr(cli, "_main", _main)
    assert main(["design", "x.json"]) == status
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"elastic-hinf design: {word} (no output was written or replaced)"]


def test_an_import_error_of_no_signal_is_not_taken_for_one(monkeypatch):
    import diagrams.cli as cli

    def _main(argv):
        raise ImportError("no module named nothing")

    monkeypatch.setattr(cli, "_main", _main)
    with pytest.raises(ImportError):
        main(["design", "x.json"])


def test_version_prints_the_version_of_pyproject(capsys):
    import tomllib
    from pathlib import Path

    expected = tomllib.loads((Path(__file__).resolve().parents[2] / "pyproject.toml").read_text())
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"elastic-hinf {expected['project']['version']}"
