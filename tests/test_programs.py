"""Programs kept across processes (calib.solve.programs): the same results, never a stale program."""

import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from calib.solve import programs

ROOT = Path(__file__).resolve().parents[1]


def _program(static, x, tree):
    scale, offset = static
    return jnp.sin(x) * scale + tree["a"].sum(), {"b": tree["b"] * offset}


@pytest.fixture
def folder(tmp_path, monkeypatch):
    programs.forget()
    monkeypatch.setattr(programs, "folder", lambda: tmp_path)
    return tmp_path


def _args():
    return jnp.linspace(0.0, 1.0, 7), {"a": jnp.arange(3.0), "b": jnp.ones((2, 2))}


def test_a_kept_program_gives_the_traced_programs_result(folder, monkeypatch):
    x, tree = _args()
    want = jax.jit(_program, static_argnums=0)((2.0, 3.0), x, tree)
    first = programs.compiled(_program, (2.0, 3.0), x, tree)(x, tree)
    assert len(list(folder.glob("*.bin"))) == 1
    # a new process: nothing in memory, the program comes from the file, not from a trace
    programs.forget()
    monkeypatch.setattr(jax.export, "export", lambda *a, **k: pytest.fail("traced again"))
    again = programs.compiled(_program, (2.0, 3.0), x, tree)(x, tree)
    for out in (first, again):
        np.testing.assert_array_equal(out[0], want[0])
        np.testing.assert_array_equal(out[1]["b"], want[1]["b"])


def test_other_static_values_or_shapes_are_other_programs(folder):
    x, tree = _args()
    programs.compiled(_program, (2.0, 3.0), x, tree)
    programs.compiled(_program, (2.0, 3.5), x, tree)
    programs.compiled(_program, (2.0, 3.0), x[:5], tree)
    programs.compiled(_program, (2.0, 3.0), x.astype(jnp.float32), tree)
    assert len(list(folder.glob("*.bin"))) == 4
    assert programs.count(_program) == 4
    out = programs.compiled(_program, (2.0, 3.5), x, tree)(x, tree)
    np.testing.assert_allclose(out[1]["b"], 3.5)


def test_a_process_holds_at_most_max_programs_the_least_recently_used_dropped(monkeypatch):
    monkeypatch.setattr(programs, "MAX_PROGRAMS", 3)
    monkeypatch.setattr(programs, "folder", lambda: None)
    programs.forget()
    x, tree = _args()
    for k in (0.0, 1.0, 2.0, 0.0, 3.0):          # 0.0 used again before 3.0 comes
        out = programs.compiled(_program, (k, 1.0), x, tree)(x, tree)
        np.testing.assert_allclose(out[0], np.sin(x) * k + 3.0, rtol=1e-6)
    assert [key[2] for key in programs._MEMORY] == [repr((2.0, 1.0)), repr((0.0, 1.0)),
                                                     repr((3.0, 1.0))]


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="Linux' memory maps")
def test_compiling_ever_more_programs_keeps_the_memory_maps_bounded(monkeypatch):
    """Each compiled program holds memory maps of its own; a process may have 65,530. With
    programs dropped beyond MAX_PROGRAMS, 60 programs end where the first 10 left the count."""
    def maps():
        return len(Path("/proc/self/maps").read_text().splitlines())

    monkeypatch.setattr(programs, "MAX_PROGRAMS", 4)
    monkeypatch.setattr(programs, "folder", lambda: None)
    programs.forget()
    x, tree = _args()
    counts = []
    for k in range(60):
        programs.compiled(_program, (float(k), 2.0), x, tree)(x, tree)
        counts.append(maps())
    grown_early, grown_late = counts[9] - counts[0], counts[59] - counts[9]
    assert grown_late <= max(grown_early, 20), counts


def test_a_damaged_file_is_replaced_not_run(folder, monkeypatch):
    x, tree = _args()
    programs.compiled(_program, (2.0, 3.0), x, tree)
    (path,) = folder.glob("*.bin")
    path.write_bytes(b"not a program")
    programs.forget()
    out = programs.compiled(_program, (2.0, 3.0), x, tree)(x, tree)
    np.testing.assert_allclose(out[1]["b"], 3.0)
    assert path.read_bytes() != b"not a program"


def test_swapped_kept_programs_are_rebuilt_not_run(folder):
    """Two kept programs whose files are swapped (each loads fine, but belongs to the other
    key, with other input shapes): both are exported again and give their own results."""
    x, tree = _args()
    programs.compiled(_program, (2.0, 3.0), x, tree)
    programs.compiled(_program, (2.0, 3.0), x[:5], tree)
    a, b = sorted(folder.glob("*.bin"))
    blob_a, blob_b = a.read_bytes(), b.read_bytes()
    a.write_bytes(blob_b)
    b.write_bytes(blob_a)
    programs.forget()
    long = programs.compiled(_program, (2.0, 3.0), x, tree)(x, tree)
    short = programs.compiled(_program, (2.0, 3.0), x[:5], tree)(x[:5], tree)
    assert long[0].shape == (7,) and short[0].shape == (5,)
    np.testing.assert_allclose(long[0], np.sin(np.asarray(x)) * 2 + 3)
    for path in (a, b):  # each file holds its own program again: its header names its key
        assert path.read_bytes().startswith(programs.MAGIC + path.stem.encode() + b"\n")


def test_a_second_calib_fit_reuses_the_kept_programs_and_fits_the_same(small_fit, tmp_path):
    cache = tmp_path / "cache"
    reports = []
    for run in range(2):
        rep = tmp_path / f"report{run}.json"
        p = subprocess.run([sys.executable, "-m", "calib.cli", "fit",
                            str(small_fit), "-o", str(tmp_path / "f.toml"),
                            "--report", str(rep), "--quiet"], capture_output=True, text=True,
                           env={**os.environ, "CALIB_CACHE": str(cache)})
        assert p.returncode == 0, p.stderr
        reports.append(json.loads(rep.read_text()))
        if run == 0:
            kept = sorted(f.name for f in (cache / "calib-export").iterdir())
            assert kept and all(name.endswith(".bin") for name in kept)
    assert sorted(f.name for f in (cache / "calib-export").iterdir()) == kept
    assert reports[0]["parameters"] == reports[1]["parameters"]
    assert reports[0]["solver"]["steps"] == reports[1]["solver"]["steps"]


def test_the_key_holds_the_sources_of_model_and_calib():
    """A program kept by other code is not found: the key hashes model/'s and calib/'s
    sources (a solve whose outputs changed got the old program's from the cache folder when
    the key hashed none)."""
    found = {p.relative_to(ROOT).as_posix() for p in programs.sources()}
    want = {p.relative_to(ROOT).as_posix() for d in ("model", "calib")
            for p in (ROOT / d).rglob("*.py")}
    assert want and found == want
    assert "calib/solve/least_squares.py" in found and "model/lighting.py" in found
