"""The `calib` command: render, fit and export scene files (DESIGN.md, "The command line")."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


def _jax_cache() -> None:
    """Persistent XLA compilation cache, so a second `calib fit` skips compiling."""
    import jax

    folder = os.environ.get("CALIB_CACHE", str(Path.home() / ".cache" / "calib" / "jax"))
    jax.config.update("jax_compilation_cache_dir", folder)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)


def _view(scene, view: int) -> int:
    if not 0 <= view < len(scene.views):
        raise ValueError(f"--view {view}: the scene has {len(scene.views)} view(s), "
                         f"valid: 0..{len(scene.views) - 1}")
    return view


def cmd_render(args) -> int:
    from model import load_scene, render, to_uint8

    from .io import write_png

    scene = load_scene(args.scene)
    view = _view(scene, args.view)
    if args.backend == "opengl":
        from model.opengl import render_gl

        img = render_gl(scene, view)
    else:
        img = to_uint8(render(scene, view))
    write_png(args.output, img)
    print(f"wrote {args.output} ({scene.width}x{scene.height}, view {view}, {args.backend})")
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="calib", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("render", help="render a scene file to PNG")
    r.add_argument("scene", type=Path)
    r.add_argument("-o", "--output", type=Path, required=True)
    r.add_argument("--view", type=int, default=0)
    r.add_argument("--backend", choices=("model", "opengl"), default="model",
                   help="the JAX model (default) or real OpenGL through OSMesa")
    r.set_defaults(run=cmd_render)
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    _jax_cache()
    from model import CameraError, MeshError, SceneError, StateError

    from .io import OutputError

    try:
        return args.run(args)
    except (SceneError, StateError, MeshError, CameraError, OutputError, ValueError) as e:
        print(f"calib {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
