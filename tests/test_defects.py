"""Regressions of the hostile-input defects: every one is a one-line error naming the file and
key (or an output written safely), never a traceback, a lost input or a silent wrong result."""

import os
import stat

import pytest

import calib.cli


def test_an_output_onto_an_input_is_refused(job):
    s, t = job.dir / "scene.toml", job.dir / "target.png"
    _, err = job("render", s, "-o", s)
    assert "is an input of this command" in err[0] and "scene.toml" in err[0]
    _, err = job("fit", s, "-o", job.dir / "f.toml", "--report", s, "--quiet")
    assert "--report" in err[0] and "input" in err[0]
    _, err = job("fit", s, "-o", t, "--quiet")
    assert "target.png" in err[0]
    os.link(s, job.dir / "alias.toml")                       # another name of the same file
    _, err = job("export", s, "--format", "toml", "-o", job.dir / "alias.toml", "--force")
    assert "input" in err[0]
    _, err = job("fit", s, "-o", job.dir / "same.toml", "--report", job.dir / "same.toml")
    assert "also the output of -o" in err[0]


def test_an_output_onto_a_folder_is_an_error(job):
    (job.dir / "folder").mkdir()
    _, err = job("render", job.dir / "scene.toml", "-o", job.dir / "folder")
    assert "is a folder" in err[0]


@pytest.mark.skipif(os.geteuid() != 0, reason="making a device node needs root")
def test_a_character_device_is_written_into_not_replaced(job):
    dev = job.dir / "null"
    os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))     # a copy of /dev/null
    code, _ = job("render", job.dir / "scene.toml", "-o", dev, ok=True)
    assert code == 0 and stat.S_ISCHR(os.stat(dev).st_mode)


@pytest.mark.parametrize("edit, words", [
    (lambda d: d.update(materials=5), "materials = 5: expected a [materials] table"),
    (lambda d: d.update(views=5), "views = 5: expected [[views]] entries"),
    (lambda d: d.update(lights={"position": [0, 0, 1, 0]}), "write [[lights]]"),
    (lambda d: d["objects"][0]["params"].update(segments=200000), "at most 10000"),
    (lambda d: d["objects"][0]["params"].update(segments="many"), "params.segments = 'many': expected a number"),
    (lambda d: d["camera"].update(far=1e308), "camera.far = 1e+308: too large"),
    (lambda d: d["camera"].update(eye=[1e308, 0, 0]), "camera.eye[0] = 1e+308: too large"),
    (lambda d: d["views"][0].update(weight=1e308), "views[0].weight = 1e+308: too large"),
    (lambda d: d["materials"]["paint"].update(diffuse=[1e308, 0, 0, 1]), "diffuse[0] = 1e+308: too large; |value| <= 3.4e+38"),
    (lambda d: d.update(viewport={"width": 16384, "height": 16384}), "needs about"),
])
def test_bad_scene_files_are_one_clear_line(job, edit, words, monkeypatch):
    monkeypatch.setenv("CALIB_MEMORY_LIMIT", "16G")
    _, err = job("render", job.dir / "scene.toml", "-o", job.dir / "o.png", edit=edit)
    assert words in err[0] and "scene.toml" in err[0], err


def test_a_binary_scene_file_names_the_file(job):
    (job.dir / "scene.toml").write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff")
    _, err = job("render", job.dir / "scene.toml", "-o", job.dir / "o.png")
    assert "scene.toml" in err[0] and "not a text (UTF-8) scene file" in err[0]


@pytest.mark.parametrize("args, words", [
    (["--max-steps", "-5"], "--max-steps"), (["--max-steps", "0"], "--max-steps"),
    (["--prior-weight", "nan"], "--prior-weight"), (["--prior-weight", "-1"], "--prior-weight"),
    (["--free", "lights[0].spot_cutoff"], "180 means no spot"),
])
def test_bad_fit_arguments_are_one_clear_line(job, args, words):
    _, err = job("fit", job.dir / "scene.toml", "-o", job.dir / "f.toml", "--quiet", *args,
                 edit=(lambda x: x["lights"][0].update(spot_cutoff=180.0)) if "spot" in words
                 else None)
    assert words in err[0], err


@pytest.mark.parametrize("content, words", [
    (b"", "is empty"), (b"not an image", "cannot read the target image"),
    # a PNG header announcing 20000 x 20000 pixels: refused from the header, never decoded
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + (20000).to_bytes(4, "big") * 2 + b"\x08\x02\x00\x00\x00",
     "20000x20000"),
])
def test_bad_target_files_are_one_clear_line(job, content, words):
    (job.dir / "target.png").write_bytes(content)
    _, err = job("fit", job.dir / "scene.toml", "-o", job.dir / "f.toml", "--quiet")
    assert words in err[0] and "target.png" in err[0], err


def test_a_long_valid_output_name_is_written(job):
    name = job.dir / ("o" * 246 + ".png")                  # 250 characters
    code, _ = job("render", job.dir / "scene.toml", "-o", name, ok=True)
    assert code == 0 and name.is_file()


def test_a_degenerate_mesh_renders_with_a_warning(job):
    obj = job.dir / "point.obj"
    obj.write_text("v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n")
    code, err = job("render", job.dir / "scene.toml", "-o", job.dir / "o.png", ok=True,
                    edit=lambda d: d.update(objects=[{"mesh": "point.obj", "material": "paint"}]))
    assert code == 0 and "warning" in err[0] and "zero area" in err[0]


def test_an_obj_with_too_many_triangles_is_refused_before_it_is_built(job, monkeypatch):
    import model.mesh

    monkeypatch.setattr(model.mesh, "MAX_TRIANGLES", 1)
    (job.dir / "two.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n")
    _, err = job("render", job.dir / "scene.toml", "-o", job.dir / "o.png",
                 edit=lambda d: d.update(objects=[{"mesh": "two.obj", "material": "paint"}]))
    assert "2 triangles; at most 1" in err[0]


def test_an_unexpected_error_is_one_line_with_the_way_to_the_traceback(job, monkeypatch):
    def broken(args):
        raise RuntimeError("something inside")

    monkeypatch.setattr(calib.cli, "cmd_render", broken)     # a bug inside `calib render`
    argv = ["render", job.dir / "scene.toml", "-o", job.dir / "o.png"]
    code, err = job(*argv)
    assert code == 1 and "internal error: RuntimeError: something inside" in err[0]
    assert "--debug" in err[0]
    with pytest.raises(RuntimeError, match="something inside"):
        calib.cli.main([str(a) for a in argv] + ["--debug"])
