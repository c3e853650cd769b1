"""`calib export`: the C header drawn by real OpenGL, round trips of every format, bad input."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from calib.tables import TableError, build_table, dumps, export, load_table, materials_from_table
from calib.tables.cheader import c_name, c_names
from calib.tables.export import ExportError
from calib.tables.io import OutputError
from calib.testing import assert_images_match
from model.fields import FIELDS
from model import load_scene, render, to_uint8

from export_data import SCENE, run_calib as _calib, write_scene as _write_scene

C_DIR = Path(__file__).with_name("c")
# the fitted scene has a value the images cannot fix: each export of it warns (the warning
# and the marks are tests/test_export_marks.py's)
pytestmark = pytest.mark.filterwarnings("ignore::calib.tables.identified.UnidentifiedWarning")



def _bits(x) -> np.ndarray:
    return np.asarray(x, np.float32).reshape(-1).view(np.uint32)


def _assert_same_lighting(table: dict, lighting) -> None:
    """Every material, light and light-model number of `table` is the float32 of `lighting`."""
    for name, m in lighting.materials.items():
        for side, got in ((m, table["materials"][name]),
                          (m.back, table["materials"][name].get("back"))):
            assert (side is None) == (got is None), name
            for f in FIELDS["material"] if side is not None else ():
                assert np.array_equal(_bits(got[f.name]), _bits(getattr(side, f.name))), \
                    (name, f.name)
    assert len(table["lights"]) == len(lighting.lights)
    for light, got in zip(lighting.lights, table["lights"]):
        for f in FIELDS["light"]:
            want = getattr(light, f.name)
            if f.numeric:
                assert np.array_equal(_bits(got[f.name]), _bits(want)), f.name
            else:
                assert got[f.name] == want, f.name
    assert np.array_equal(_bits(table["light_model"]["ambient"]),
                          _bits(lighting.light_model.ambient))


# ------------------------------------------------------------------ end to end with real OpenGL
def _need(ok: bool, why: str) -> None:
    if not ok:
        if os.environ.get("CI"):
            pytest.fail(f"{why} (CI is set: the C end-to-end test must run)")
        pytest.skip(why)


def _compile(args: list[str], cwd: Path) -> None:
    r = subprocess.run(args, cwd=cwd, capture_output=True, text=True)
    assert r.returncode == 0, f"{' '.join(args)} failed:\n{r.stderr}"


def _geometry(scene, path: Path) -> None:
    """The text file tests/c/draw_scene.c reads: camera matrices, then the mesh as GL
    primitives (a fan of one face with provoking vertex 0 is one GL_POLYGON)."""
    mesh, cam = scene.mesh, scene.views[0].camera
    order = list(scene.lighting.materials)
    tri, prov, face = mesh.triangles, mesh.provoking, mesh.face
    prims, t = [], 0
    while t < len(tri):
        u = t
        if prov[t] == 0:
            while u + 1 < len(tri) and prov[u + 1] == 0 and face[u + 1] == face[t]:
                u += 1
            idx, mode = [tri[t][0], tri[t][1], *(tri[k][2] for k in range(t, u + 1))], 1
        else:
            idx, mode = list(tri[t]), 0
        prims.append((order.index(mesh.material_names[mesh.material[tri[t][0]]]), mode, idx))
        t = u + 1
    lines = [f"{scene.width} {scene.height} {int(scene.shade_model == 'smooth')} "
             f"{int(scene.framebuffer_srgb)}",
             " ".join(map(repr, map(float, scene.background))),
             " ".join(repr(float(x)) for x in np.asarray(cam.projection).T.reshape(-1)),
             " ".join(repr(float(x)) for x in np.asarray(cam.modelview).T.reshape(-1)),
             f"{len(prims)} {sum(len(idx) for _, _, idx in prims)}"]
    for mat, mode, idx in prims:
        lines.append(f"{mat} {mode} {len(idx)}")
        lines += [" ".join(repr(float(x)) for x in (*mesh.positions[i], *mesh.normals[i]))
                  for i in idx]
    path.write_text("\n".join(lines) + "\n")


def _toolchain(tmp_path: Path) -> tuple[str, str]:
    """gcc and g++, where they and OSMesa's headers and library are there (else a skip)."""
    gcc, gxx = shutil.which("gcc"), shutil.which("g++")
    _need(gcc is not None and gxx is not None, "gcc and g++ are needed to compile the header")
    probe = tmp_path / "probe.c"
    probe.write_text("#include <GL/osmesa.h>\nint main(void) { return 0; }\n")
    r = subprocess.run([gcc, str(probe), "-lOSMesa", "-o", str(tmp_path / "probe")],
                       capture_output=True, text=True)
    _need(r.returncode == 0, "OSMesa headers or library missing (apt-get install "
          f"libosmesa6-dev): {r.stderr.strip()[:200]}")
    return gcc, gxx


def _strict(gcc: str, gxx: str, folder: Path) -> tuple[list[str], list[str]]:
    return ([gcc, "-std=c89", "-pedantic", "-Wall", "-Wextra", "-Werror", "-I", str(folder)],
            [gxx, "-x", "c++", "-pedantic", "-Wall", "-Wextra", "-Werror", "-I", str(folder)])


def _draw(scene, folder: Path) -> np.ndarray:
    """(H, W, 3) uint8: `scene` drawn by the compiled tests/c/draw_scene.c (folder/draw)."""
    _geometry(scene, folder / "geometry.txt")
    r = subprocess.run([str(folder / "draw"), "geometry.txt", "out.rgba"], cwd=folder,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    raw = np.fromfile(folder / "out.rgba", np.uint8)
    return raw.reshape(scene.height, scene.width, 4)[::-1, :, :3]


def test_c_header_draws_through_osmesa_as_the_model_renders(tmp_path, gl):
    gcc, gxx = _toolchain(tmp_path)
    scene_path = _write_scene(tmp_path)
    header = export(scene_path, "c", tmp_path / "lighting.h")
    text = header.read_text()
    for decl in ("#include <GL/gl.h>", "#ifndef CALIB_LIGHTING_H",
                 "static const GLfloat STEEL_BEAM_DIFFUSE[4] = { 0.6f, 0.15f, 0.1f, 1.0f };",
                 "static const GLfloat M_2X4_SHININESS = 10.0f;", "PANEL_BACK_SHININESS = 64.0f",
                 "enum calib_material {", "CALIB_STEEL_BEAM,", "CALIB_M_2X4,", "CALIB_PANEL\n",
                 "glDisable(GL_LIGHT2);", "glPushMatrix();", "glLoadIdentity();"):
        assert decl in text, decl
    assert "GL_FRAMEBUFFER_SRGB" not in text        # display-space lighting, GL's default

    strict_c, strict_cxx = _strict(gcc, gxx, tmp_path)
    _compile(strict_c + [str(C_DIR / "draw_scene.c"), "-o", "draw", "-lOSMesa"], tmp_path)
    _compile(strict_c + ["-c", str(C_DIR / "header_only.c"), "-o", "header_only.o"], tmp_path)
    for src in ("draw_scene.c", "header_only.c"):
        _compile(strict_cxx + ["-fsyntax-only", str(C_DIR / src)], tmp_path)

    scene = load_scene(scene_path)
    img = _draw(scene, tmp_path)
    ours = to_uint8(render(scene))
    diff = np.abs(img.astype(int) - ours.astype(int)).max(axis=-1)
    assert (diff <= 1).mean() >= 0.995, f"{(diff <= 1).mean():.4%} of pixels within 1/255"
    # and as a renderer's CI checks its frames (calib check --images): within the default
    # ΔE00 thresholds, the expected, obtained and difference images kept if not
    assert_images_match(img, ours, artifacts=tmp_path / "artifacts", name="c_header")
    drawn = np.any(img != np.rint(np.asarray(scene.background) * 255).astype(np.uint8), -1)
    assert drawn.mean() > 0.5           # the objects fill the view: the check compares them
    back = img[12:35, 27:42]            # the far-left panel shows its back material (blue)
    assert np.all(back[..., 2] > 2 * back[..., 1])
    # the header sets exactly the GL state of the reference renderer (model/opengl.py)
    assert np.array_equal(img, gl(scene))


def test_c_header_of_a_framebuffer_srgb_scene_enables_it_and_draws_as_the_model(tmp_path, gl):
    """`framebuffer_srgb = true`: calib_apply_lights() enables GL_FRAMEBUFFER_SRGB and the
    header says what the framebuffer needs; a program that draws into an sRGB framebuffer
    object with it gets Mesa's frame of the scene exactly and the model's within 1/255."""
    gcc, gxx = _toolchain(tmp_path)
    text = SCENE.replace('shade_model = "smooth"\n',
                         'shade_model = "smooth"\nframebuffer_srgb = true\n', 1)
    scene_path = _write_scene(tmp_path, text)
    header = export(scene_path, "c", tmp_path / "lighting.h").read_text()
    apply_lights = header[header.index("void calib_apply_lights(void)"):]
    assert "glEnable(GL_FRAMEBUFFER_SRGB);" in apply_lights
    assert "#define GL_FRAMEBUFFER_SRGB 0x8DB9" in header
    opening = " ".join(header[:header.index("*/")].split())
    for need in ("GL 3.0 or ARB_framebuffer_sRGB", "GLX_FRAMEBUFFER_SRGB_CAPABLE_ARB",
                 "WGL_FRAMEBUFFER_SRGB_CAPABLE_ARB", "EGL_GL_COLORSPACE_SRGB_KHR",
                 "GL_SRGB8_ALPHA8 color attachment", "before glClear"):
        assert need in opening, need
    strict_c, strict_cxx = _strict(gcc, gxx, tmp_path)
    _compile(strict_c + [str(C_DIR / "draw_scene.c"), "-o", "draw", "-lOSMesa"], tmp_path)
    _compile(strict_cxx + ["-fsyntax-only", str(C_DIR / "header_only.c")], tmp_path)

    scene = load_scene(scene_path)
    assert scene.framebuffer_srgb
    img = _draw(scene, tmp_path)
    assert np.array_equal(img, gl(scene))
    ours = to_uint8(render(scene))
    diff = np.abs(img.astype(int) - ours.astype(int)).max(axis=-1)
    assert (diff <= 1).mean() >= 0.995, f"{(diff <= 1).mean():.4%} of pixels within 1/255"
    plain = to_uint8(render(load_scene(_write_scene(tmp_path, SCENE, "plain.toml"))))
    assert np.abs(img.astype(int) - plain.astype(int)).max() > 40    # really encoded


# -------------------------------------------------------------------------------- round trips
@pytest.mark.parametrize("fmt", ["toml", "json"])
def test_table_round_trip_is_bit_exact(tmp_path, fmt):
    scene_path = _write_scene(tmp_path)
    out = export(scene_path, fmt, tmp_path / f"table.{fmt}")
    table = load_table(out)
    scene = load_scene(scene_path)
    _assert_same_lighting(table, scene.lighting_for(0))
    rebuilt = materials_from_table(table)
    for name, m in scene.lighting.materials.items():
        for f in FIELDS["material"]:
            assert np.array_equal(_bits(getattr(rebuilt[name], f.name)), _bits(getattr(m, f.name)))
    assert table["schema"] == 1
    assert table["source"]["scene"] == str(scene_path)
    assert len(table["source"]["sha256"]) == 64
    assert table["fit"]["status"] == "successful" and table["fit"]["steps"] == 12
    assert table["fit"]["targets"] == [{"path": "target.png", "sha256": "ab12"}]
    assert table["fit"]["image_errors"]["ssim"] == 0.998
    p = table["parameters"]["materials.steel-beam.diffuse"]
    assert p["stderr"] == [0.001, 0.0015, 0.002] and p["identified"] == [True, True, False]
    assert table["parameters"]["lights[0].spot_cutoff"]["ci_high"] == [40.5]
    assert [light["path"] for light in table["lights"]] == ["lights[0]", "lights[1]", "lights[2]"]


@pytest.mark.parametrize("fmt", ["toml", "json"])
def test_framebuffer_srgb_round_trips(tmp_path, fmt):
    """The table says whether the scene draws into an sRGB framebuffer, reads back so, and
    writes the same header from the loaded table; a table without the key reads as false."""
    text = SCENE.replace('shade_model = "smooth"\n',
                         'shade_model = "smooth"\nframebuffer_srgb = true\n', 1)
    for srgb, scene_text in ((True, text), (False, SCENE)):
        table = load_table(export(_write_scene(tmp_path, scene_text, f"{srgb}.toml"), fmt,
                                  tmp_path / f"table-{srgb}.{fmt}"))
        assert table["source"]["framebuffer_srgb"] is srgb
        assert ("glEnable(GL_FRAMEBUFFER_SRGB);" in dumps(table, "c")) is srgb
        assert ("GL_FRAMEBUFFER_SRGB" in dumps(table, "md")) is srgb
    del table["source"]["framebuffer_srgb"]            # a table written before the key
    assert "GL_FRAMEBUFFER_SRGB" not in dumps(table, "c")


@pytest.mark.parametrize("fmt", ["toml", "json"])
def test_loaded_table_writes_every_format_as_the_original(tmp_path, fmt):
    """A table read back converts to any format exactly as the table it was written from."""
    table = build_table(_write_scene(tmp_path))
    path = tmp_path / f"table.{fmt}"
    path.write_text(dumps(table, fmt))
    loaded = load_table(path)
    for out in ("c", "toml", "json", "csv", "md"):
        assert dumps(loaded, out) == dumps(table, out), out


def test_rig_lights_follow_the_view(tmp_path):
    text = SCENE.replace("[[lights]]\nframe = \"world\"", "[rig]\npreset = \"thesis\"\n"
                         "view_scale = 2.0\n\n[[lights]]\nframe = \"world\"", 1)
    text += '\n[[views]]\neye = [4.0, 2.0, 3.0]\n\n[[views]]\neye = [-3.0, 1.0, 4.0]\n'
    scene_path = _write_scene(tmp_path, text)
    scene = load_scene(scene_path)
    t0, t1 = build_table(scene_path, 0), build_table(scene_path, 1)
    _assert_same_lighting(t0, scene.lighting_for(0))
    _assert_same_lighting(t1, scene.lighting_for(1))
    assert t0["lights"][0]["position"] != t1["lights"][0]["position"]
    assert [light["path"] for light in t0["lights"]][4:6] == ["rig", "lights[5]"]
    assert np.float32(t0["rig"]["attenuation"]) == np.float32(scene.rig.atten())
    assert np.float32(t0["rig"]["attenuation"]) == np.float32(2.0 ** (-1 / 3))  # S > 1: S^(-1/3)
    with pytest.raises(TableError, match="2 view"):
        build_table(scene_path, 2)


def test_csv_parses_back_to_the_same_numbers(tmp_path):
    scene_path = _write_scene(tmp_path)
    out = export(scene_path, "csv", tmp_path / "table.csv")
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    lighting = load_scene(scene_path).lighting_for(0)
    by = {(r["kind"], r["name"]): r for r in rows}
    for name, m in lighting.materials.items():
        for kind, side in (("material", m), ("back_material", m.back)):
            if side is None:
                assert (kind, name) not in by
                continue
            for f in FIELDS["material"]:
                got = [np.float32(by[kind, name][c]) for c in f.columns()]
                assert np.array_equal(_bits(got), _bits(getattr(side, f.name))), (name, f.name)
    for i, light in enumerate(lighting.lights):
        row = by["light", f"GL_LIGHT{i}"]
        assert row["enabled"] == str(light.enabled).lower() and row["frame"] == light.frame
        for f in (f for f in FIELDS["light"] if f.numeric):
            got = [np.float32(row[c]) for c in f.columns()]
            assert np.array_equal(_bits(got), _bits(getattr(light, f.name)))
    steel = by["material", "steel-beam"]
    assert [float(steel[f"diffuse_{c}_stderr"]) for c in "rgb"] == [0.001, 0.0015, 0.002]
    assert "diffuse_a_stderr" not in steel and "ambient_r_stderr" not in steel
    assert by["material", "panel"]["diffuse_r_stderr"] == ""
    assert float(by["light", "GL_LIGHT0"]["spot_cutoff_stderr"]) == 0.25


def test_markdown_shows_values_and_uncertainties(tmp_path):
    scene_path = _write_scene(tmp_path)
    text = export(scene_path, "md", tmp_path / "table.md").read_text()
    assert "## Materials" in text and "## Lights" in text and "## Light model" in text
    assert ("| steel-beam | diffuse_b | 0.3 0.1 0.1 1.0 | 0.6 0.15 0.1 1.0 | 0.001 0.0015 n.i. – "
            "| [0.598, 0.602] [0.147, 0.153] n.i. – |") in text
    assert "| panel (back) |  |" in text and "status successful" in text
    assert ("image errors: RMSE (of 255) 0.41, mean ΔE00 0.2, 95th percentile ΔE00 0.6, "
            "SSIM 0.998") in text
    assert "rmse_255" not in text and "delta_e" not in text
    header = next(line for line in text.splitlines() if line.startswith("| name | enabled"))
    assert "| spot_cutoff | ± | 95% interval |" in header
    assert "| 40.0 | 0.25 | [39.5, 40.5] |" in text


def test_scene_without_fit_exports_values_only(tmp_path):
    scene_path = _write_scene(tmp_path, SCENE[:SCENE.index("[fit]")])
    table = build_table(scene_path)
    assert "fit" not in table and "parameters" not in table
    assert "_stderr" not in dumps(table, "csv") and "±" not in dumps(table, "md")
    assert "Fitted from" not in dumps(table, "c")


# ---------------------------------------------------------------------------------- bad input
def test_unknown_fit_schema_names_file_and_versions(tmp_path):
    scene_path = _write_scene(tmp_path, SCENE.replace("schema = 1", "schema = 99"))
    with pytest.raises(TableError) as e:
        build_table(scene_path)
    assert str(scene_path) in str(e.value) and "99" in str(e.value)
    assert "supported versions: 1" in str(e.value)
    assert not (tmp_path / "out.h").exists()


def test_unknown_table_schema_is_refused(tmp_path):
    scene_path = _write_scene(tmp_path)
    for fmt in ("json", "toml"):
        out = export(scene_path, fmt, tmp_path / f"t.{fmt}")
        out.write_text(out.read_text().replace('"schema": 1', '"schema": 7')
                       .replace("schema = 1", "schema = 7"))
        with pytest.raises(TableError, match=r"t\.%s.*schema = 7.*supported versions: 1" % fmt):
            load_table(out)


def test_material_names_map_to_c_identifiers_by_the_documented_rule():
    assert c_name("steel-beam") == "STEEL_BEAM"
    assert c_name("2x4") == "M_2X4"
    assert c_name("gl") == "M_GL" and c_name("glass") == "GLASS"
    assert c_name("--a  b--") == "A_B" and c_name("é") == "M"
    with pytest.raises(ExportError, match="'a-b' and 'a_b' both map to the C name A_B"):
        c_names(["a-b", "a_b"])
    with pytest.raises(ExportError, match="'Steel' and 'steel'"):
        c_names(["Steel", "steel"])


def test_generated_identifier_collision_is_an_error(tmp_path):
    text = SCENE.replace("[materials.2x4]", "[materials.panel_back]\n\n[materials.2x4]")
    scene_path = _write_scene(tmp_path, text)
    with pytest.raises(ExportError, match="PANEL_BACK_AMBIENT.*'panel_back'.*'panel'"):
        export(scene_path, "c", tmp_path / "x.h")
    assert not (tmp_path / "x.h").exists()


def test_unwritable_paths_are_clear_errors_and_write_nothing(tmp_path):
    scene_path = _write_scene(tmp_path)
    with pytest.raises(OutputError, match="cannot write"):
        export(scene_path, "json", tmp_path / "missing" / "t.json")
    assert not (tmp_path / "missing").exists()
    (tmp_path / "afile").write_text("x")
    with pytest.raises(OutputError, match="afile"):
        export(scene_path, "json", tmp_path / "afile" / "t.json")
    (tmp_path / "adir").mkdir()
    with pytest.raises(OutputError, match="adir"):
        export(scene_path, "json", tmp_path / "adir", force=True)
    assert (tmp_path / "adir").is_dir() and not list((tmp_path / "adir").iterdir())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir", "afile", "fitted.toml",
                                                         "panels.obj"]


def test_read_only_folder_is_a_clear_error(tmp_path, monkeypatch):
    scene_path = _write_scene(tmp_path)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    if hasattr(os, "geteuid") and os.geteuid() == 0:   # root writes anyway: refuse as for a user
        import calib.tables.io

        def refuse(*args, **kwargs):
            raise PermissionError(13, "Permission denied")

        monkeypatch.setattr(calib.tables.io.tempfile, "mkstemp", refuse)
    try:
        with pytest.raises(OutputError, match=r"ro/t\.csv: cannot write here \(Permission denied"):
            export(scene_path, "csv", ro / "t.csv")
        assert not list(ro.iterdir())
    finally:
        ro.chmod(0o755)


def test_cli_existing_file_needs_force(tmp_path, capsys, monkeypatch):
    scene_path = _write_scene(tmp_path)
    out = tmp_path / "lighting.h"
    out.write_text("old header\n")
    code, err = _calib(capsys, monkeypatch, "export", scene_path, "--format", "c", "-o", out)
    assert code == 2 and "exists; pass --force" in err
    assert out.read_text() == "old header\n"
    code, err = _calib(capsys, monkeypatch, "export", scene_path, "--format", "c", "-o", out,
                       "--force")
    assert code == 0, err
    assert "calib_apply_material" in out.read_text()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_cli_errors_exit_2_and_write_nothing(tmp_path, capsys, monkeypatch):
    bad = _write_scene(tmp_path, SCENE.replace("schema = 1", "schema = 99"), "bad.toml")
    code, err = _calib(capsys, monkeypatch, "export", bad, "--format", "json", "-o",
                       tmp_path / "t.json")
    assert code == 2 and "bad.toml" in err and "supported versions: 1" in err
    good = _write_scene(tmp_path)
    code, err = _calib(capsys, monkeypatch, "export", good, "--format", "md", "-o",
                       tmp_path / "t.md", "--view", "3")
    assert code == 2 and "--view 3" in err and "1 view(s)" in err
    code, err = _calib(capsys, monkeypatch, "export", good, "--format", "csv", "-o",
                       tmp_path / "no" / "t.csv")
    assert code == 2 and "no does not exist" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml", "fitted.toml",
                                                         "panels.obj"]
