"""The held-out rig's references (examples/references/heldout_rig, experiments/splits.py):
their scene files are what the study writes, their GL lights are the Mitsuba lights as the
thesis rig's are converted, at the gain between the two camera exposures, and their exposure
follows the folders' rule, recomputed from the stored targets."""

from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))
HELD = ROOT / "examples" / "references" / "heldout_rig"
INDEX = json.loads((HELD / "heldout_rig.json").read_text())["folders"]


@pytest.mark.parametrize("name", sorted(INDEX))
def test_a_heldout_rig_folder_is_lit_and_exposed_as_recorded(name):
    import reference_exposure as rx
    import splits

    entry = INDEX[name]
    text = (HELD / name / "scene.toml").read_text()
    assert text == splits.held_scene_text(name, entry["size"], entry["view_exposure"],
                                          entry["gl_gain"])
    # the rule, from the stored 16-bit targets and masks alone
    record, _ = rx.expose_folder(HELD / name, entry["storage_scale"])
    assert record["camera_exposure"] == entry["camera_exposure"]
    assert np.isclose(entry["gl_gain"], entry["camera_exposure"] /
                      entry["thesis_camera_exposure"], rtol=1e-12)
    # GL's light k at the folder's center (attenuation 1 / (q D²)) = gain x the point light's
    # radiance on a facing Lambertian surface of albedo 1, I / (π D²); GL's ambient likewise
    doc = tomllib.loads(text)
    assert len(doc["lights"]) == len(entry["lights"]) == len(splits.LIGHTS)
    for gl, light in zip(doc["lights"], entry["lights"]):
        d = np.linalg.norm(np.subtract(gl["position"][:3], splits.refs.FOLDERS[name]["center"]))
        assert np.isclose(d, light["distance"], rtol=1e-4)
        att = 1.0 / (gl["quadratic_attenuation"] * d * d)
        expected = entry["gl_gain"] * np.asarray(light["intensity"]) / (np.pi * d * d)
        np.testing.assert_allclose(np.asarray(gl["diffuse"][:3]) * att, expected, rtol=1e-4)
        assert gl["constant_attenuation"] == gl["linear_attenuation"] == 0.0
        assert gl["ambient"][:3] == [0.0, 0.0, 0.0] and gl["frame"] == "world"
    np.testing.assert_allclose(doc["light_model"]["ambient"][:3],
                               entry["gl_gain"] * np.asarray(entry["environment_radiance"]),
                               rtol=1e-5)
