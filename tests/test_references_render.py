"""The Mitsuba 3 reference set (experiments/references.py, examples/references/).

A tiny render (32x32, one material view) is made again, in a process of its own, and compared
with the committed one, with the variant this machine picks and with an LLVM older than 19
named (Mitsuba comes with `pip install -e '.[references]'`; without it those tests skip,
except in CI (CI set), where a missing mitsuba is a failure), and the committed targets are
checked: 16-bit, consistent with their sRGB copies and scene files, masks on the GL mesh, and
each folder's exposure the brightest 1/3-stop step at which at most 1% of its counted display
values are 255.
"""

from __future__ import annotations

import glob
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
REFS = ROOT / "examples" / "references"
sys.path.insert(0, str(ROOT / "experiments"))


_CHILD = """
import json, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
import mitsuba_variant, references
_, variant = mitsuba_variant.select_variant()
np.save(sys.argv[3], references.render_tiny(**json.loads(sys.argv[2])))
print(json.dumps(dict(variant=variant)))
"""


def render_tiny_apart(tmp_path, **env) -> tuple[np.ndarray, str, str]:
    """tiny.json's render (references.render_tiny, variant "auto") in a process of its own,
    with `env` added to this one's environment, so that an abort inside Mitsuba is this
    test's failure, with the child's stderr, not a dead test worker. Skips without
    mitsuba (outside CI). Returns the image, the variant picked and the child's stderr."""
    if importlib.util.find_spec("mitsuba") is None:
        if os.environ.get("CI"):
            raise AssertionError("mitsuba is required in CI: pip install -e '.[references]'")
        pytest.skip("mitsuba is not installed; pip install -e '.[references]'")
    meta = json.loads((REFS / "tiny" / "tiny.json").read_text())
    out = tmp_path / "tiny.npy"
    proc = subprocess.run([sys.executable, "-c", _CHILD, str(ROOT / "experiments"),
                           json.dumps(meta["args"]), str(out)], env={**os.environ, **env},
                          capture_output=True, text=True, timeout=600)
    died = f" (signal {-proc.returncode})" if proc.returncode < 0 else ""
    assert proc.returncode == 0, f"the Mitsuba render exited {proc.returncode}{died}:\n" + \
        "\n".join(proc.stderr.splitlines()[-30:])
    return np.load(out), json.loads(proc.stdout.splitlines()[-1])["variant"], proc.stderr


def assert_agrees_with_the_committed_render(new: np.ndarray) -> None:
    """Any variant (llvm_ad_rgb or scalar_rgb) draws other random numbers than the committed
    render's, so the images differ by Monte Carlo noise: tiny.json holds its level, the RMS
    difference of two renders with different seeds. Two independent renders differ by about
    that, so the RMS difference must stay within 1.5 times it (a wrong light, material,
    camera or mirror image is many times larger), and the means within 1 % (noise moves the
    mean by about 0.1 %)."""
    meta = json.loads((REFS / "tiny" / "tiny.json").read_text())
    ref = np.load(REFS / "tiny" / "render.npy").astype(np.float64)
    assert new.shape == ref.shape == (meta["args"]["size"],) * 2 + (3,)
    rms = float(np.sqrt(np.mean((new - ref) ** 2)))
    assert rms <= 1.5 * meta["noise_rms"] + 1e-7, (rms, meta["noise_rms"])
    assert abs(new.mean() - ref.mean()) <= 0.01 * ref.mean()
    assert ref.max() > 10 * meta["noise_rms"]                 # the committed render is no blank


def test_tiny_render_agrees_with_the_committed_one(tmp_path):
    """The render with the variant this machine picks (llvm_ad_rgb with an LLVM >= 19)."""
    new, variant, _ = render_tiny_apart(tmp_path)
    assert variant in ("llvm_ad_rgb", "scalar_rgb")
    assert_agrees_with_the_committed_render(new)


def older_llvm() -> str | None:
    """A libLLVM older than 19 that Dr.Jit's LLVM backend starts on (>= 15): the one
    libOSMesa links (libosmesa6 brings libLLVM-15.so.1 on Debian 12), else any installed."""
    from mitsuba_variant import installed_llvm, name_version

    osmesa = sorted(glob.glob("/usr/lib/*/libOSMesa.so*") + glob.glob("/usr/lib*/libOSMesa.so*"))
    ldd = shutil.which("ldd")          # (ldconfig lives in /sbin, not on every PATH)
    linked = subprocess.run([ldd, osmesa[0]], capture_output=True, text=True).stdout \
        if osmesa and ldd else ""
    candidates = re.findall(r"=> (\S*libLLVM\S*)", linked) + list(installed_llvm())
    return next((p for p in candidates if 15 <= (name_version(p) or 0) < 19), None)


def test_an_llvm_older_than_19_gets_scalar_rgb_and_renders(tmp_path):
    """DRJIT_LIBLLVM_PATH naming OSMesa's LLVM 15 (with which llvm_ad_rgb passes a probe and
    aborts the first render): scalar_rgb, one line on stderr naming the library and its
    version, and the render agrees with the committed one."""
    from mitsuba_variant import name_version

    lib = older_llvm()
    if lib is None:
        pytest.skip("no libLLVM 15..18 installed (libosmesa6 brings one)")
    new, variant, stderr = render_tiny_apart(tmp_path, DRJIT_LIBLLVM_PATH=lib)
    assert variant == "scalar_rgb"
    why = [line for line in stderr.splitlines() if line.startswith("mitsuba: scalar_rgb")]
    assert len(why) == 1 and lib in why[0] and f"LLVM {name_version(lib)}." in why[0], stderr
    assert_agrees_with_the_committed_render(new)


def test_the_llvm_rule_reads_versions_from_names_and_from_dr_jit():
    """Where no LLVM 19 is installed, the rule itself: the major version in Debian's and
    LLVM's file names, LLVM 19.1 accepted, 15.0.6 and a backend that did not start refused
    with the library named."""
    from mitsuba_variant import llvm_refusal, name_version

    assert [name_version(p) for p in ("/usr/lib/x86_64-linux-gnu/libLLVM-15.so.1",
                                      "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1",
                                      "/usr/lib/llvm-19/lib/libLLVM.so", "/opt/libfoo.so")] \
        == [15, 19, 19, None]
    assert llvm_refusal("/usr/lib/libLLVM.so.19.1", (19, 1, 0)) is None
    why = llvm_refusal("/usr/lib/libLLVM-15.so.1", (15, 0, 6))
    assert "/usr/lib/libLLVM-15.so.1" in why and "LLVM 15.0.6" in why and "19" in why
    assert "did not start" in llvm_refusal(None, None)


def _views():
    index = json.loads((REFS / "references.json").read_text())
    return [(name, v["view"]) for name, f in index["folders"].items() for v in f["views"]]


@pytest.mark.parametrize("name, view", _views())
def test_targets_are_16_bit_and_match_their_scene_file(name, view):
    """viewN.png reads back as 16 bits (pypng; Pillow and imageio's default plugin would
    return 8 of them), with more than 256 distinct values, and agrees with its sRGB copy
    through the scene file's encoding and exposure; the mask is 8-bit 0/255."""
    import imageio.v3 as iio
    import png
    from reference_materials import linear_to_srgb

    folder = REFS / name
    scene = tomllib.loads((folder / "scene.toml").read_text())
    v = scene["views"][view]
    assert v["target"] == f"view{view}.png" and v["encoding"] == "linear"
    width, height, rows, info = png.Reader(filename=str(folder / v["target"])).asDirect()
    assert info["bitdepth"] == 16 and info["planes"] == 3
    target = np.vstack([np.asarray(r, np.uint16) for r in rows]).reshape(height, width, 3)
    assert (width, height) == (scene["viewport"]["width"], scene["viewport"]["height"])
    assert len(np.unique(target)) > 256
    shown = v["exposure"] * target / 65535.0          # the view as the fit shows it
    srgb = iio.imread(folder / f"view{view}_srgb.png").astype(int)
    expected = np.rint(linear_to_srgb(shown) * 255).astype(int)
    # the copy is made from the stored values at the view's exposure: equal, but for a value
    # a float rounding puts on the other side of a half
    assert np.abs(expected - srgb).max() <= 1
    assert np.mean(expected != srgb) < 1e-3
    mask = iio.imread(folder / v["mask"])
    assert mask.dtype == np.uint8 and set(np.unique(mask)) <= {0, 255} and mask.any()


def test_scene_files_load_and_masks_lie_on_the_gl_mesh():
    """Each folder's scene.toml loads with the project's parser (the new view keys removed
    while the parser does not know them), has 6 views of which 2 are held out, and every
    counted mask pixel is covered by the project's rasterization of the GL-side mesh (a
    mirrored or shifted camera would fail here)."""
    import imageio.v3 as iio
    import reference_folders as folders
    from model.render import prepare

    for name in folders.FOLDERS:
        path = REFS / name / "scene.toml"
        doc = tomllib.loads(path.read_text())
        assert len(doc["views"]) == 6
        assert sum(v.get("holdout", False) for v in doc["views"]) == 2
        scene = folders.gl_scene(path.read_text(), path.parent)
        for i, view in enumerate(scene.views):
            mask = iio.imread(view.mask) > 0
            covered = prepare(scene, i).frags.coverage()
            assert mask.sum() > 1000 and not (mask & ~covered).any(), (name, i)


def test_each_folder_is_exposed_to_clip_at_most_one_percent():
    """The photographer's rule, recomputed through the fit's own target loading
    (calib.problem.targets: the scene file's exposure, the 16-bit PNG, the mask): at each
    folder's view exposure s · k at most 1% of the counted display values (every channel of
    every counted pixel of every view, rounded to 8 bits) are 255; a third of a stop brighter
    more than 1% would be, unless k is already 1; every view has the same exposure, k is
    2^(-j/3), and references.json records the fractions found here."""
    from calib.problem.targets import load_target
    from model import load_scene

    index = json.loads((REFS / "references.json").read_text())["folders"]
    assert set(index) >= {"masonry", "concrete", "aluminum_polished", "aluminum_brushed",
                          "wood", "steel", "building", "frame"}
    for name, entry in index.items():
        scene = load_scene(REFS / name / "scene.toml")
        exposure = {float(v.exposure) for v in scene.views}
        assert len(exposure) == 1, name
        (exposure,) = exposure
        k = entry["camera_exposure"]
        assert np.isclose(exposure, entry["storage_scale"] * k, rtol=1e-12), name
        j = -3 * np.log2(k)
        assert k <= 1 and abs(j - round(j)) < 1e-9, (name, k)
        targets = [load_target(scene, i) for i in range(len(scene.views))]

        def at_255(gain, ts=targets):
            shown = [np.rint(255 * t.display(gain)[t.counted]) for t in ts]
            return np.mean(np.concatenate(shown) == 255)

        assert at_255(exposure) <= 0.01, name
        assert np.isclose(at_255(exposure), entry["clipped_display_fraction"], atol=1e-9), name
        assert np.isclose(at_255(entry["storage_scale"]), entry["clipped_display_fraction_k1"],
                          atol=1e-9), name
        if k < 1:
            assert at_255(exposure * 2 ** (1 / 3)) > 0.01, name
