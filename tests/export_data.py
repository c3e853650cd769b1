"""The export tests' fitted scene (tests/data/export) and how they run `calib` in process."""

from __future__ import annotations

from pathlib import Path

DATA = Path(__file__).with_name("data") / "export"
SCENE = (DATA / "fitted.toml").read_text()   # what the file says it is, in its comments


def write_scene(folder: Path, text: str = SCENE, name: str = "fitted.toml") -> Path:
    """The fitted scene (or `text`) as folder/name, beside its mesh panels.obj."""
    (folder / "panels.obj").write_bytes((DATA / "panels.obj").read_bytes())
    path = folder / name
    path.write_text(text)
    return path


def run_calib(capsys, monkeypatch, *args) -> tuple[int, str]:
    """`calib ARGS` in this process (its programs in the session cache of conftest.py): the
    exit status and what it printed on stderr."""
    import calib.cli

    monkeypatch.setenv("CALIB_CACHE", "off")  # main() leaves the cache conftest.py set
    code = calib.cli.main([str(a) for a in args])
    return code, capsys.readouterr().err
