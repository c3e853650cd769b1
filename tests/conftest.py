"""Shared test setup: float64 available, real OpenGL (Mesa through OSMesa) required, property
tests reproducible, and one compilation cache for the whole session.

- In CI (CI=true) a missing OSMesa is a failure, not a skip: the oracle tests are the truth.
- Hypothesis runs the "ci" profile unless HYPOTHESIS_PROFILE says otherwise: derandomized and
  without the example database, so a test run passes or fails the same way on every machine
  (never by the luck of a draw). The wider random exploration is
  `HYPOTHESIS_PROFILE=explore STRESS_FACTOR=10 python -m pytest tests/test_stress.py`
  (docs/developer.md).
- The tests, the `calib` processes they start and the notebooks' kernels share one
  persistent compilation cache (CALIB_CACHE) for the session, so each program is compiled
  once, not in every process.
- They compile with cheap XLA CPU settings (TEST_XLA_FLAGS, unless XLA_FLAGS is set): the
  suite spends most of its time compiling programs it runs a few times, and these settings
  take 40% of its CPU time off (docs/developer.md). The product sets level 0 only for
  the programs a fit runs once (calib.solve.programs).
"""

import os
import tempfile
from pathlib import Path

# before anything starts XLA's CPU backend (it reads the flags once); inherited by the `calib`
# processes and notebook kernels the tests start
TEST_XLA_FLAGS = "--xla_backend_optimization_level=0 --xla_cpu_use_fusion_emitters=false"
os.environ.setdefault("XLA_FLAGS", TEST_XLA_FLAGS)

import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

import model  # noqa: E402,F401  (enables jax float64)

settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
settings.register_profile("explore", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

_CACHE = tempfile.TemporaryDirectory(prefix="calib-test-cache-")
os.environ.setdefault("CALIB_CACHE", str(Path(_CACHE.name) / "jax"))
if os.environ["CALIB_CACHE"].lower() != "off":
    from calib.solve.programs import use_cache

    use_cache(os.environ["CALIB_CACHE"])


@pytest.fixture(scope="session")
def gl():
    """`render_gl(scene, view=0, lighting=None) -> (H, W, 3) uint8` from real OpenGL."""
    from model.opengl import available, render_gl

    try:
        available()
    except RuntimeError as e:
        if os.environ.get("CI"):
            raise
        pytest.skip(str(e))
    return render_gl


@pytest.fixture
def small_fit(tmp_path):
    """A small fitting job on disk: examples/scenes/highlight.toml at 48x48, its material at
    OpenGL's defaults, fitted to the model's 8-bit render of the original (`target.png`).
    Returns the scene file's path."""
    import tomli_w

    from calib.tables.io import write_png
    from examples.scenes import doc, scene
    from model import render, to_uint8

    d = doc("highlight")
    d["viewport"] = {"width": 48, "height": 48}
    write_png(tmp_path / "target.png", to_uint8(render(scene(d))))
    d["materials"] = {name: {} for name in d["materials"]}
    d["views"] = [{"target": "target.png"}]
    path = tmp_path / "fit.toml"
    path.write_text(tomli_w.dumps(d))
    return path


@pytest.fixture
def job(tmp_path, capsys, monkeypatch):
    """A small valid job on disk (scene.toml, target.png) and `run(*argv)` -> (exit code,
    stderr lines), with the contract checked on the way: no traceback, and on failure one
    line, nothing written, every input unchanged."""
    import hashlib

    import tomli_w

    import calib.cli
    from calib.tables.io import write_png
    from examples.scenes import doc, scene
    from model import render, to_uint8

    monkeypatch.setenv("CALIB_CACHE", "off")        # main() leaves the cache conftest.py set
    d = doc("highlight")
    d["viewport"] = {"width": 24, "height": 24}
    write_png(tmp_path / "target.png", to_uint8(render(scene(d))))
    d["views"] = [{"target": "target.png"}]
    (tmp_path / "scene.toml").write_text(tomli_w.dumps(d))

    def digest():
        return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
                for p in tmp_path.iterdir() if p.is_file()}

    def run(*argv, edit=None, ok=False):
        if edit is not None:
            changed = doc("highlight") | {"viewport": {"width": 24, "height": 24},
                                          "views": [{"target": "target.png"}]}
            edit(changed)
            text = changed if isinstance(changed, str) else tomli_w.dumps(changed)
            (tmp_path / "scene.toml").write_text(text)
        before = digest()
        code = calib.cli.main([str(a) for a in argv])
        err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
        assert not any("Traceback" in line for line in err), err
        if not ok:
            assert code != 0 and len(err) == 1, (code, err)
            assert digest() == before, "a failed command changed or wrote a file"
        return code, err

    run.dir = tmp_path
    return run


@pytest.fixture
def notebook(tmp_path, monkeypatch):
    """`notebook(name)` executes notebooks/<name> top to bottom in a python3 kernel with
    notebooks/ as its working directory, given the session's compilation cache first (a cell
    the saved notebook lacks), and checks that it was saved without outputs and wrote only to
    its temporary folder. The executed copy is left in tmp_path, for a look after a failure."""
    import nbformat
    from nbclient import NotebookClient

    folder = Path(__file__).resolve().parents[1] / "notebooks"

    def run(name: str) -> None:
        nb = nbformat.read(folder / name, as_version=4)
        assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), \
            f"{name} is saved with outputs; clear them before committing"
        monkeypatch.setenv("CALIB_NOTEBOOK_OUT", str(tmp_path / "out"))
        monkeypatch.setenv("MPLBACKEND", "Agg")
        if os.environ["CALIB_CACHE"].lower() != "off":
            nb.cells.insert(0, nbformat.v4.new_code_cell(
                "from calib.solve.programs import use_cache\n"
                f"use_cache({os.environ['CALIB_CACHE']!r})"))
        client = NotebookClient(nb, timeout=300, kernel_name="python3",
                                resources={"metadata": {"path": str(folder)}})
        before = sorted(p.name for p in folder.iterdir())
        try:
            client.execute()   # raises CellExecutionError, naming the cell, if any cell fails
        finally:
            nbformat.write(nb, tmp_path / name)
        assert (tmp_path / "out").is_dir()
        assert sorted(p.name for p in folder.iterdir()) == before, "a notebook wrote into notebooks/"

    return run


def pytest_addoption(parser):
    parser.addoption("--compile-times", action="store_true",
                     help="print the seconds JAX spent tracing, lowering and compiling programs "
                          "and reading them from the cache (jax.monitoring; in this process: "
                          "use -n 0)")


def pytest_configure(config):
    if config.getoption("--compile-times"):
        from collections import Counter

        from jax import monitoring

        config._compile_times = Counter()
        monitoring.register_event_duration_secs_listener(
            lambda event, seconds, **_: config._compile_times.update({event: seconds}))


def pytest_terminal_summary(terminalreporter, config):
    times = getattr(config, "_compile_times", None)
    if times is not None:
        terminalreporter.section("JAX compile times (s)")
        for event, seconds in times.most_common():
            terminalreporter.write_line(f"{seconds:9.1f}  {event}")
