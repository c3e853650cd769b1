"""The scenes the model is compared on with real OpenGL (Mesa through OSMesa), scene by scene:
every projection, both viewers and sidednesses, attenuation, spots in both frames, eight
lights, flat shading, the thesis rig. Used by tests/test_oracle.py and
experiments/oracle_agreement.py; `OPEN_OBJ` is the mesh of the back-face scene (write it as
`open.obj` beside the scene).
"""

import copy

W, H = 120, 90
WARM = {"ambient": [0.25, 0.15, 0.1, 1], "diffuse": [0.7, 0.45, 0.3, 1],
        "specular": [0.5, 0.5, 0.4, 1], "shininess": 24.0}
COOL = {"ambient": [0.1, 0.15, 0.25, 1], "diffuse": [0.25, 0.45, 0.75, 1],
        "specular": [0.3, 0.3, 0.3, 1], "shininess": 8.0}
BASE = {
    "viewport": {"width": W, "height": H},
    "camera": {"projection": "perspective", "fovy": 40.0, "near": 1.0, "far": 50.0,
               "eye": [2.5, 1.8, 4.0], "center": [0.0, 0.0, 0.0], "up": [0, 1, 0]},
    "render": {"background": [0.05, 0.1, 0.15]},
    "materials": {"warm": WARM, "cool": COOL},
    "lights": [{"position": [1.0, 2.0, 3.0, 0.0], "diffuse": [0.8, 0.8, 0.8, 1],
                "specular": [0.6, 0.6, 0.6, 1], "ambient": [0.1, 0.1, 0.1, 1]}],
    "objects": [{"mesh": "sphere", "material": "warm", "params": {"radius": 1.0}},
                {"mesh": "box", "material": "cool", "params": {"size": 0.9},
                 "translate": [1.3, -0.4, 0.6]}],
}


def scene_of(**changes):
    doc = copy.deepcopy(BASE)
    for key, value in changes.items():
        if value is None:
            doc.pop(key, None)
        elif isinstance(value, dict) and isinstance(doc.get(key), dict):
            doc[key] = {**doc[key], **value}
        else:
            doc[key] = value
    return doc


SPOT = {"position": [0.0, 3.0, 2.0, 1.0], "spot_direction": [0.0, -1.5, -1.0],
        "spot_cutoff": 35.0, "spot_exponent": 6.0, "diffuse": [1, 0.9, 0.8, 1],
        "specular": [1, 1, 1, 1]}
CASES = {
    "smooth_perspective_infinite_viewer": scene_of(),
    "flat": scene_of(render={"shade_model": "flat"}),
    "frustum": scene_of(camera={"projection": "frustum", "left": -0.5, "right": 0.6,
                                "bottom": -0.4, "top": 0.4, "near": 1.0, "far": 30.0}),
    "ortho": scene_of(camera={"projection": "ortho", "left": -1.8, "right": 1.8,
                              "bottom": -1.35, "top": 1.35, "near": 0.5, "far": 20.0}),
    "local_viewer": scene_of(light_model={"local_viewer": True}),
    "two_sided_back_material_from_behind": scene_of(
        light_model={"two_side": True, "local_viewer": True},
        materials={"warm": {**WARM, "back": {"diffuse": [0.1, 0.8, 0.2, 1],
                                             "ambient": [0.3, 0.0, 0.3, 1],
                                             "specular": [0.9, 0.9, 0.9, 1],
                                             "shininess": 60.0}},
                   "cool": COOL},
        objects=[{"mesh": "open.obj", "material": "warm"}]),
    "one_sided_from_behind": scene_of(objects=[{"mesh": "open.obj", "material": "warm"}]),
    "point_constant_attenuation": scene_of(lights=[{"position": [2, 2, 2, 1],
                                                    "constant_attenuation": 0.7}]),
    "point_linear_attenuation": scene_of(lights=[{"position": [2, 2, 2, 1], "frame": "world",
                                                  "linear_attenuation": 0.3}]),
    "point_quadratic_attenuation": scene_of(lights=[{"position": [-2, 1, 2, 1], "frame": "world",
                                                     "quadratic_attenuation": 0.08,
                                                     "specular": [1, 1, 1, 1]}]),
    "spot_world": scene_of(lights=[{**SPOT, "frame": "world", "linear_attenuation": 0.1}],
                           light_model={"local_viewer": True}),
    "spot_eye": scene_of(lights=[{**SPOT, "frame": "eye", "position": [0.5, 0.5, 0.0, 1.0],
                                  "spot_direction": [-0.1, -0.2, -1.0], "spot_cutoff": 12.0}]),
    "directional_spot": scene_of(lights=[{"position": [0, 0, 1, 0], "spot_cutoff": 60.0,
                                          "spot_exponent": 2.0}]),
    "emission": scene_of(materials={"warm": {**WARM, "emission": [0.3, 0.1, 0.0, 1]},
                                    "cool": {**COOL, "emission": [0.0, 0.2, 0.3, 1]}}),
    "eight_lights_one_disabled": scene_of(lights=[
        {"position": [1, 0, 0, 0], "diffuse": [0.2, 0.0, 0.0, 1], "specular": [0.2, 0.2, 0.2, 1]},
        {"position": [0, 1, 0, 0], "diffuse": [0.0, 0.2, 0.0, 1]},
        {"position": [0, 0, 1, 0], "diffuse": [0.0, 0.0, 0.2, 1], "enabled": False},
        {"position": [2, 2, 2, 1], "diffuse": [0.2, 0.2, 0.0, 1], "frame": "world"},
        {"position": [-2, 2, 2, 1], "diffuse": [0.0, 0.2, 0.2, 1], "linear_attenuation": 0.1},
        {"position": [0, -2, 2, 1], "diffuse": [0.2, 0.0, 0.2, 1], "frame": "world",
         "spot_direction": [0, 1, -1], "spot_cutoff": 45.0},
        {"position": [0, 0, 3, 1], "ambient": [0.1, 0.1, 0.1, 1], "specular": [0.5, 0.5, 0.5, 1]},
        {"position": [-1, -1, 1, 0], "diffuse": [0.15, 0.15, 0.15, 1]}]),
    "shininess_0_and_128": scene_of(materials={"warm": {**WARM, "shininess": 0.0},
                                               "cool": {**COOL, "shininess": 128.0}}),
    "disabled_only_light": scene_of(lights=[{"enabled": False}]),
    "thesis_rig_far_plane": {
        "viewport": {"width": 200, "height": 150},
        "camera": {"projection": "perspective", "fovy": 30.0, "near": 1.0, "far": 9999999.0,
                   "eye": [55.0, 28.0, 75.0], "center": [0.0, 8.0, 0.0], "up": [0, 1, 0]},
        "light_model": {"preset": "thesis"}, "rig": {"preset": "thesis", "view_scale": 1.0},
        "render": {"background": [0.1, 0.1, 0.15]},
        "materials": {m: {"preset": m} for m in ("masonry", "concrete", "aluminum")},
        "objects": [{"mesh": "building"}]},
    "thesis_rig_zoomed_frame_all_materials": {
        "viewport": {"width": 200, "height": 150},
        "camera": {"projection": "perspective", "fovy": 30.0, "near": 1.0, "far": 9999999.0,
                   "eye": [20.0, 14.0, 26.0], "center": [0.0, 3.0, 0.0], "up": [0, 1, 0]},
        "light_model": {"preset": "thesis"}, "rig": {"preset": "thesis", "view_scale": 2.5},
        "materials": {m: {"preset": m} for m in ("masonry", "concrete", "aluminum", "wood",
                                                  "steel")},
        "objects": [{"mesh": "frame"}]},
    "thesis_rig_dome_flat": {
        "viewport": {"width": 160, "height": 120},
        "camera": {"projection": "perspective", "fovy": 30.0, "near": 1.0, "far": 9999999.0,
                   "eye": [0.0, 25.0, 40.0], "center": [0.0, 4.0, 0.0], "up": [0, 1, 0]},
        "light_model": {"preset": "thesis"}, "rig": {"preset": "thesis", "view_scale": 0.8},
        "render": {"shade_model": "flat"},
        "materials": {m: {"preset": m} for m in ("steel", "concrete")},
        "objects": [{"mesh": "dome"}]},
}

OPEN_OBJ = """# an open, wavy sheet: seen from the side whose faces point away from the camera
v -1.5 -1.2 0.2
v 0 -1.2 -0.3
v 1.5 -1.2 0.2
v -1.5 0 -0.2
v 0 0 0.3
v 1.5 0 -0.2
v -1.5 1.2 0.2
v 0 1.2 -0.3
v 1.5 1.2 0.2
f 1 5 2
f 1 4 5
f 2 6 3
f 2 5 6
f 4 8 5
f 4 7 8
f 5 9 6
f 5 8 9
"""
