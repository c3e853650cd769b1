"""Which Mitsuba 3 variant this machine can run (experiments/references.py, the tests).

`llvm_ad_rgb` runs on Dr.Jit's LLVM backend, which loads a shared libLLVM at import: the one
DRJIT_LIBLLVM_PATH names, else one it finds. Dr.Jit 1.x accepts LLVM >= 15, but its render
kernels use intrinsics that LLVM before 19 cannot compile for x86: with the LLVM 15 that
libosmesa6 brings on Debian 12, a one-multiply probe passes and the first render aborts the
process ("LLVM ERROR: Cannot select: ... fmaximum"). So the LLVM variant is used only with an
LLVM >= 19, as Dr.Jit itself reports the version of the library it loaded (the file name says
it where Dr.Jit cannot); otherwise `scalar_rgb`, with one line on stderr saying why.
"""

from __future__ import annotations

import functools
import glob
import os
import re
import sys

MIN_LLVM = 19
VARIANTS = ("auto", "llvm_ad_rgb", "scalar_rgb")
SEARCH = ("/usr/lib/*/libLLVM*.so*", "/usr/lib/llvm-*/lib/libLLVM*.so*",
          "/usr/local/lib/libLLVM*.so*")     # Debian's and a local install's places


def name_version(path: str) -> int | None:
    """The LLVM major version in a library's file name, or in that of the file it links to
    (libLLVM-15.so.1, libLLVM.so.19.1, libLLVM-19.so, llvm-19/lib/libLLVM.so); None if
    neither says."""
    for p in (path, os.path.realpath(path)):
        m = re.search(r"libLLVM-(\d+)|libLLVM\.so\.(\d+)|llvm-(\d+)/lib/", p)
        if m:
            return int(next(g for g in m.groups() if g))
    return None


def installed_llvm() -> dict[str, int | None]:
    """The shared LLVM libraries in the usual places, one path per file (symbolic links to
    the same file dropped), with the major version their names say."""
    out, seen = {}, set()
    for path in sorted(p for pattern in SEARCH for p in glob.glob(pattern)
                       if not p.endswith(".a")):
        real = os.path.realpath(path)
        if real not in seen:
            seen.add(real)
            out[path] = name_version(path)
    return out


def loaded_llvm(dr) -> tuple[str | None, tuple[int, int, int] | None]:
    """The libLLVM this process has loaded (from /proc/self/maps, else DRJIT_LIBLLVM_PATH)
    and the version Dr.Jit reports for it (None when its LLVM backend did not start; the
    file name's major version where this Dr.Jit cannot say)."""
    path = os.environ.get("DRJIT_LIBLLVM_PATH")
    try:
        with open("/proc/self/maps") as maps:
            path = next((line.split()[-1] for line in maps if "/libLLVM" in line), path)
    except OSError:
        pass
    if not dr.has_backend(dr.JitBackend.LLVM):
        return path, None
    try:
        version = tuple(dr.detail.llvm_version())
    except AttributeError:
        version = (-1, -1, -1)
    if version[0] < 0:                               # this Dr.Jit does not report it
        major = name_version(path) if path else None
        version = (major, 0, 0) if major else None
    return path, version


def llvm_refusal(path: str | None, version: tuple[int, int, int] | None) -> str | None:
    """Why the LLVM variant must not run with the library Dr.Jit loaded; None if it may."""
    if version is not None and version[0] >= MIN_LLVM:
        return None
    hint = (f"install LLVM >= {MIN_LLVM} (Debian: libllvm{MIN_LLVM}) or set "
            f"DRJIT_LIBLLVM_PATH to its libLLVM")
    if version is None:
        named = os.environ.get("DRJIT_LIBLLVM_PATH")
        where = f" from DRJIT_LIBLLVM_PATH={named}" if named else ""
        return f"Dr.Jit's LLVM backend did not start{where}; {hint}"
    how = "named by DRJIT_LIBLLVM_PATH" if os.environ.get("DRJIT_LIBLLVM_PATH") else "found"
    return (f"the LLVM Dr.Jit loaded ({how}: {path}) is LLVM "
            f"{'.'.join(map(str, version))}, and its renders abort below LLVM {MIN_LLVM}; {hint}")


@functools.cache
def llvm_decision() -> str | None:
    """Why this process must not run llvm_ad_rgb (None if it may), decided once: without
    DRJIT_LIBLLVM_PATH, the newest LLVM >= 19 in the usual places is named to Dr.Jit before it
    is imported (it would otherwise load the first it finds, maybe an older one); then the
    version of the library it loaded decides, and a one-multiply probe."""
    if "drjit" not in sys.modules and not os.environ.get("DRJIT_LIBLLVM_PATH"):
        usable = [(v, p) for p, v in installed_llvm().items() if v and v >= MIN_LLVM]
        if usable:
            os.environ["DRJIT_LIBLLVM_PATH"] = max(usable)[1]
    import drjit as dr
    import mitsuba as mi

    why = llvm_refusal(*loaded_llvm(dr))
    if why is None:
        try:
            mi.set_variant("llvm_ad_rgb")
            dr.eval(mi.Float([1.0, 2.0]) * 2.0)
        except Exception as e:                         # noqa: BLE001  (any failure: refuse)
            why = f"llvm_ad_rgb failed its probe ({type(e).__name__}: {e})"
    return why


@functools.cache
def say_why(why: str) -> None:
    """The one line on stderr (once a process) saying why "auto" picked scalar_rgb."""
    print(f"mitsuba: scalar_rgb, not llvm_ad_rgb: {why}", file=sys.stderr, flush=True)


def select_variant(want: str = "auto"):
    """Import mitsuba and set a variant: "scalar_rgb"; "llvm_ad_rgb" (an error naming the
    reason if its LLVM is older than 19 or the backend fails a probe); or "auto": llvm_ad_rgb
    where it may run, else scalar_rgb and one line on stderr (once a process) saying why.
    Returns (mitsuba module, variant name)."""
    if want not in VARIANTS:
        raise ValueError(f"Mitsuba variant {want!r}: one of {', '.join(VARIANTS)}")
    why = llvm_decision() if want != "scalar_rgb" else "scalar_rgb was asked for"
    if want == "llvm_ad_rgb" and why is not None:
        raise RuntimeError(f"Mitsuba variant llvm_ad_rgb: {why}")
    import mitsuba as mi

    if want == "auto" and why is not None:
        say_why(why)
    variant = "llvm_ad_rgb" if why is None else "scalar_rgb"
    mi.set_variant(variant)
    return mi, variant
