"""The notebooks execute headless from a fresh checkout: each runs top to bottom in a python3
kernel with notebooks/ as its working directory, writing only to a temporary folder."""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


@pytest.mark.parametrize("name", ["quickstart.ipynb", "identifiability.ipynb", "references.ipynb"])
def test_notebook_runs(name, tmp_path, monkeypatch):
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), \
        f"{name} is saved with outputs; clear them before committing"
    monkeypatch.setenv("CALIB_NOTEBOOK_OUT", str(tmp_path / "out"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    client = NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(NOTEBOOKS)}})
    before = sorted(p.name for p in NOTEBOOKS.iterdir())
    try:
        client.execute()   # raises CellExecutionError, naming the cell, if any cell fails
    finally:
        nbformat.write(nb, tmp_path / name)   # the executed copy, for a look after a failure
    assert (tmp_path / "out").is_dir()
    assert sorted(p.name for p in NOTEBOOKS.iterdir()) == before, "a notebook wrote into notebooks/"
