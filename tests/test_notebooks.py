"""Every notebook in notebooks/ executes top to bottom without error (outputs are not saved).

The notebooks run two at a time (each in its own kernel process), once per session, in a
module fixture; each notebook's test reports its own error."""

import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


def test_there_are_notebooks():
    assert any(p.name.startswith("01_") for p in NOTEBOOKS)


def _execute(path: Path, workdir: Path):
    """None if ``path`` executes, else the exception it raised."""
    workdir.mkdir(parents=True, exist_ok=True)
    try:
        nb = nbformat.read(path, as_version=4)
        for cell in nb.cells:
            if cell.cell_type == "code":
                assert not cell.outputs, f"{path.name}: outputs must be cleared in the repository"
        NotebookClient(nb, timeout=600, kernel_name="python3",
                       resources={"metadata": {"path": str(workdir)}}).execute()
    except Exception as e:  # reported by the notebook's own test
        return e
    return None


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    root = tmp_path_factory.mktemp("notebooks")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MPLBACKEND", "Agg")
        assert os.environ["MPLBACKEND"] == "Agg"
        with ThreadPoolExecutor(max_workers=2) as pool:
            futures = {p.name: pool.submit(_execute, p, root / p.stem) for p in NOTEBOOKS}
            return {name: f.result() for name, f in futures.items()}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_executes(path, executed):
    error = executed[path.name]
    if error is not None:
        raise error
