"""The tables: presets in, parameter tables out, and the files they live in.

- `presets`: model objects as plain tables and back, the shipped presets by name;
- `table`: the parameter table of a scene file (fitted or not), the document every format
  writes, and `load_table` to read one back;
- `export`: that table as TOML, JSON, CSV or Markdown, written atomically;
- `cheader`: as a C header a fixed-function renderer pastes in;
- `identified`: the values the images cannot fix, and how every format marks them;
- `numbers`: the shortest decimal of a float32, so tables read back bit for bit;
- `io`: atomic writes and 8- and 16-bit image files.
"""

from .._lazy import lazy

# imported on first use (calib._lazy): a command that only needs the files or the errors
# does not import the model (and jax)
lazy(__name__, {**dict.fromkeys(("FORMATS", "ExportError", "dumps", "export"), ".export"),
                "TableError": ".errors",
                **dict.fromkeys(("light_model_preset", "material_preset",
                                 "materials_from_table", "preset_names", "rig_preset"),
                                ".presets"),
                **dict.fromkeys(("build_table", "load_table"), ".table")})

__all__ = ["ExportError", "FORMATS", "TableError", "build_table", "dumps", "export",
           "light_model_preset", "load_table", "material_preset", "materials_from_table",
           "preset_names", "rig_preset"]
