"""Compiled programs kept within a process and, with a cache folder, across processes.

    run = compiled(fn, static, *args)      # fn(static, *args), traced and compiled once
    out = run(*args)                       # any args of the same tree, shapes and dtypes

XLA's persistent compilation cache (`jax_compilation_cache_dir`, set by the command line)
skips compiling, but JAX still traces and lowers the Python function in every process to find
the cache entry: for a fit's optimistix solve that is seconds. So the lowered program itself is
kept too: `jax.export` serializes it to `<cache>/calib-export/<key>.bin`, and a later process
deserializes it instead of tracing; its compile then comes from XLA's cache.

The key hashes the program's identity: the function's name, `repr(static)`, the argument tree
(which holds every static field), the leaves' shapes and dtypes, the source of `model/` and
`calib/`, the versions of the libraries that trace, the backend and the x64 flag. Any change
to those gives a new key, so a stale program is never run. Without a cache folder (the
library's default) nothing is written.

A process holds at most MAX_PROGRAMS programs, the least recently used dropped first (a later
call loads or compiles it again). Each holds its machine code in memory maps of its own, about
a hundred for a fit's larger programs, and Linux allows a process 65,530 of them: unbounded,
a process that fits some thirty reference scenes one after another is aborted by LLVM.

On a CPU every program compiles without XLA's fusion emitters (LOOPS): that takes a quarter
off the solves' and the scan's compile times and leaves their run times as they are. A program
that a fit runs once or a few times (CIEDE2000 of its images, the residual, the state) is
marked `@run_once` and compiles without the backend's optimizations too
(RUN_ONCE), which halves its compile time for a few milliseconds of run time
(docs/benchmarks.md, "Compile time").
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
import threading
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from functools import cache
from importlib import metadata
from pathlib import Path

import jax
import numpy as np

from model.fields import FIELDS

MAX_PROGRAMS = 128
_MEMORY: OrderedDict = OrderedDict()
_PENDING: dict = {}          # key -> Future of a program being compiled ahead (`ahead`)
_LOCK = threading.Lock()
_POOL: list = []             # the one background compiler thread, started on first use
LIBRARIES = ("jax", "jaxlib", "equinox", "lineax", "optimistix", "numpy")


# XLA's options on a CPU (see the module): for every program, and for one marked @run_once
LOOPS = {"xla_cpu_use_fusion_emitters": False}
RUN_ONCE = {**LOOPS, "xla_backend_optimization_level": 0}


def run_once(fn):
    """Mark `fn` as a program the fit runs once or a few times: compiled cheaply (RUN_ONCE)."""
    fn.compiler_options = RUN_ONCE
    return fn


def _options(fn) -> dict | None:
    """The XLA options fn compiles with on a CPU (LOOPS, or RUN_ONCE where it is marked);
    elsewhere XLA's own."""
    if jax.default_backend() != "cpu":
        return None
    return getattr(fn, "compiler_options", LOOPS)


ROOT = Path(__file__).resolve().parents[2]   # the folder holding model/ and calib/


def sources() -> list[Path]:
    """The Python sources of model/ and calib/, whose text is part of every program's key."""
    return [p for package in ("model", "calib") for p in sorted((ROOT / package).rglob("*.py"))]


@cache
def _fingerprint() -> str:
    """Hash of the code and libraries that decide what a program traces to."""
    h = hashlib.sha256()
    for path in sources():
        h.update(str(path.relative_to(ROOT)).encode() + path.read_bytes())
    for lib in LIBRARIES:
        h.update(f"{lib}={metadata.version(lib)};".encode())
    h.update(f"{jax.default_backend()};x64={jax.config.jax_enable_x64}".encode())
    return h.hexdigest()


def use_cache(path) -> None:
    """Keep compiled programs in folder `path` (XLA's compilation cache, and the lowered
    programs in `<path>/calib-export`), so a later process neither traces nor compiles them.
    Set it before the first compile: JAX reads XLA's cache folder once."""
    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)


def folder() -> Path | None:
    """Where programs are kept across processes: `<jax cache>/calib-export`, or None."""
    cache_dir = jax.config.jax_compilation_cache_dir
    return Path(cache_dir) / "calib-export" if cache_dir else None


def _dtype(x) -> np.dtype:
    return np.dtype(x.dtype) if hasattr(x, "dtype") else np.result_type(x)


def _signature(leaves) -> tuple:
    return tuple((np.shape(x), _dtype(x).name) for x in leaves)


# the words a key holds besides material names: GL's fields and their kinds and choices, and
# the solve's own options (calib.solve.solvers, calib.problem.residual.LOSSES, dtypes)
RESERVED = frozenset({kind for kind in FIELDS} | {f.name for fs in FIELDS.values() for f in fs}
                     | {c for fs in FIELDS.values() for f in fs for c in f.choices}
                     | {"lm", "gn", "dogleg", "bfgs", "rgb", "lab", "robust", "float32",
                        "float64", "smooth", "flat", "phong", "front", "back"})


def material_names(tree) -> tuple[str, ...]:
    """The material names a program's arguments hold: the keys of every `materials` dict in
    `tree`, in the order its leaves meet them (a dict's keys sorted)."""
    names: list[str] = []
    paths = jax.tree_util.tree_flatten_with_path(jax.tree_util.tree_unflatten(
        tree, [0] * tree.num_leaves))[0]
    for path, _ in paths:
        for a, b in zip(path, path[1:]):
            if getattr(a, "name", getattr(a, "key", None)) == "materials" and \
                    isinstance(b, jax.tree_util.DictKey) and b.key not in names:
                names.append(b.key)
    return tuple(names)


def canonical(text: str, names: tuple[str, ...]) -> str:
    """`text` (a program key's repr) with each material name, quoted as repr quotes it,
    replaced by its place in `names`: programs of scenes whose materials are named otherwise
    (every reference folder names its own) are one program. A name that is also a word of
    the key's own (a field, a solver, a loss) is left as it is, so two keys become one only
    where they differ in material names alone."""
    if any(not isinstance(n, str) or n in RESERVED or not n.isidentifier() for n in names):
        return text
    for i, name in enumerate(names):
        text = text.replace(repr(name), f"'<material {i}>'")
    return text


def _key(fn, static, tree, leaves, by_place: bool = True) -> tuple:
    """A program's identity: fn, `static` and the argument tree (by_place: material names by
    their place, `canonical`), the leaves' shapes and dtypes."""
    names = material_names(tree) if by_place else ()
    return (fn.__module__, fn.__qualname__, canonical(repr(static), names),
            canonical(repr(tree), names), _signature(leaves))


def _build(fn, static, tree, leaves, key, persist: bool, by_place: bool = True):
    """Trace, lower and compile fn(static, *args) for `leaves` (arrays or their shapes)."""
    def flat(*xs):
        return fn(static, *jax.tree_util.tree_unflatten(tree, xs))

    flat.__name__ = flat.__qualname__ = fn.__name__   # compile logs and profiles name it
    kept = folder() if persist else None
    if kept is None:
        program = jax.jit(flat)
    else:
        program = jax.jit(_exported(flat, kept, key, leaves).call)
    exe = program.lower(*leaves).compile(compiler_options=_options(fn))
    if by_place and material_names(exe.out_tree):
        raise TypeError(f"{fn.__qualname__}: its outputs hold material names, so its key must "
                        "keep them (compiled(..., by_place=False)): scenes named otherwise "
                        "would get this scene's names")
    return exe


def bucket(n: int, least: int = 1, per_octave: int = 1) -> int:
    """The size a program for n items is built with: the next of least · 2^(k / per_octave),
    rounded up to an integer (per_octave 1: powers of two; 4: steps of at most 19%). Inputs
    padded to it give problems of similar size one shape, and so one program."""
    size = least
    k = 0
    while size < n:
        k += 1
        size = math.ceil(least * 2 ** (k / per_octave))
    return size


def compiled(fn, static, *args, persist: bool = True, by_place: bool = True):
    """fn(static, *args) compiled for args of this tree, shapes and dtypes; returns a callable
    taking the same args. `static` must be hashable and have an exact repr (tuples, numbers,
    strings, frozen dataclasses of those); fn's outputs a tuple or dict of arrays. persist:
    False for a program that cannot be serialized (one holding a host callback). by_place:
    the key names materials by their place (`canonical`), so scenes named otherwise share the
    program; False for one whose outputs hold the names. A program being compiled `ahead` is
    waited for."""
    leaves, tree = jax.tree_util.tree_flatten(args)
    key = _key(fn, static, tree, leaves, by_place)
    with _LOCK:
        exe = _MEMORY.get(key)
        pending = _PENDING.pop(key, None) if exe is None else None
        if exe is not None:
            _MEMORY.move_to_end(key)
    if exe is None:
        try:
            exe = pending.result() if pending is not None else None
        except Exception:  # noqa: BLE001  (compiled again here, where its error belongs)
            exe = None
        if exe is None:
            exe = _build(fn, static, tree, leaves, key, persist, by_place)
        with _LOCK:
            _MEMORY[key] = exe
            while len(_MEMORY) > MAX_PROGRAMS:
                _MEMORY.popitem(last=False)

    def run(*args):
        return exe(*jax.tree_util.tree_leaves(args))

    return run


def ahead(fn, static, *args, persist: bool = True) -> None:
    """Start compiling fn(static, *args) on a background thread, for a later `compiled` call
    with the same key (which waits for it): a fit's later programs compile while its first
    ones compile and run (XLA compiles without holding the interpreter). Only the args'
    shapes and dtypes are read."""
    leaves, tree = jax.tree_util.tree_flatten(args)
    key = _key(fn, static, tree, leaves)
    specs = list(jax.eval_shape(lambda *xs: xs, *leaves))  # (weak types kept)
    with _LOCK:
        if key in _MEMORY or key in _PENDING:
            return
        if not _POOL:
            _POOL.append(ThreadPoolExecutor(1, thread_name_prefix="calib-compile"))
        _PENDING[key] = _POOL[0].submit(_build, fn, static, tree, specs, key, persist)


MAGIC = b"calib-program-1\n"


def _load(path: Path, name: str, specs: list):
    """The kept program at `path` if it is intact and the one asked for: its header names
    `name` (a file copied or swapped from another key is refused), its blob deserializes and
    its inputs have the shapes and dtypes of `specs`; else None (it is exported again)."""
    try:
        raw = path.read_bytes()
    except OSError:
        return None
    head = MAGIC + name.encode() + b"\n"
    if not raw.startswith(head):
        return None
    try:
        exported = jax.export.deserialize(bytearray(raw[len(head):]))
    except Exception:  # noqa: BLE001  (a damaged file: export again)
        return None
    got = [(tuple(a.shape), np.dtype(a.dtype)) for a in exported.in_avals]
    if got != [(tuple(s.shape), np.dtype(s.dtype)) for s in specs]:
        return None
    return exported


def _exported(flat, folder: Path, key: tuple, leaves):
    name = hashlib.sha256((_fingerprint() + repr(key)).encode()).hexdigest()[:32]
    path = folder / f"{name}.bin"
    specs = [jax.ShapeDtypeStruct(np.shape(x), _dtype(x)) for x in leaves]
    kept = _load(path, name, specs) if path.exists() else None
    if kept is not None:
        return kept
    exported = jax.export.export(jax.jit(flat))(*specs)
    blob = MAGIC + name.encode() + b"\n" + exported.serialize()
    tmp = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            f.write(blob)
        os.replace(tmp, path)
        tmp = None
    except OSError:
        pass  # a read-only cache only costs the next process a trace
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
    return exported


def forget() -> None:
    """Drop the programs this process holds (a later call loads or compiles them again)."""
    with _LOCK:
        for pending in _PENDING.values():
            pending.cancel()
        _PENDING.clear()
        _MEMORY.clear()


def count(fn) -> int:
    """How many programs of `fn` this process holds (one per static value and shapes)."""
    return sum(k[:2] == (fn.__module__, fn.__qualname__) for k in _MEMORY)
