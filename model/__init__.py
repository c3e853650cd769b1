"""The forward model: OpenGL 1.x fixed-function lighting and rasterization in JAX.

Importing `model` enables JAX's float64 support (`jax_enable_x64`); arrays stay float32 unless
float64 is asked for (fits and gradient checks use it).
"""

import jax

jax.config.update("jax_enable_x64", True)

from .fields import FIELDS, MAX_LIGHTS, Field, field  # noqa: E402
from .camera import Camera, CameraError, frustum, look_at, ortho, perspective  # noqa: E402
from .lighting import LightingKey, LightKey, generic_key, lighting_key, shade_vertices  # noqa: E402
from .mesh import Mesh, MeshError  # noqa: E402
from .raster import Fragments, barycentrics, composite, interpolate, rasterize  # noqa: E402
from .render import ViewGeometry, image, prepare, render, shade, to_uint8, vertex_colors  # noqa: E402
from .presets import PresetError, preset, preset_names  # noqa: E402
from .rig import RIG_LIGHTS, Rig, thesis_attenuation  # noqa: E402
from .scene import Scene, SceneError, View, load_scene, loads_scene  # noqa: E402
from .state import Light, Lighting, LightModel, Material, StateError, astype, validate  # noqa: E402
from .subdivide import subdivide  # noqa: E402

__all__ = [
    "FIELDS", "MAX_LIGHTS", "RIG_LIGHTS", "Field", "PresetError", "field", "preset",
    "preset_names", "subdivide",
    "Camera", "CameraError", "Fragments", "Light", "LightKey", "LightModel", "Lighting",
    "LightingKey", "Material", "Mesh", "MeshError", "Rig", "Scene", "SceneError", "StateError",
    "View", "ViewGeometry", "astype", "barycentrics", "composite", "frustum", "generic_key",
    "image", "interpolate", "lighting_key", "load_scene", "loads_scene", "look_at", "ortho",
    "perspective", "prepare", "rasterize", "render", "shade", "shade_vertices",
    "thesis_attenuation", "to_uint8", "validate", "vertex_colors",
]
