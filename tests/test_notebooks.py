"""The notebooks execute headless from a fresh checkout (the `notebook` fixture of
conftest.py). notebooks/references.ipynb runs in test_references_fit.py, after the same fits
in this process: its kernel then finds their programs compiled; notebooks/photos.ipynb runs
in test_photos.py."""

import pytest


@pytest.mark.parametrize("name", ["quickstart.ipynb", "identifiability.ipynb"])
def test_notebook_runs(name, notebook):
    notebook(name)
