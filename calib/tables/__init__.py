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

from .export import FORMATS, ExportError, dumps, export
from .presets import (TableError, light_model_preset, material_preset, materials_from_table,
                      preset_names, rig_preset)
from .table import build_table, load_table

__all__ = ["ExportError", "FORMATS", "TableError", "build_table", "dumps", "export",
           "light_model_preset", "load_table", "material_preset", "materials_from_table",
           "preset_names", "rig_preset"]
