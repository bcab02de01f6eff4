"""The tank's contents as the operator edits them: the world model.

- `file`: `World`, its TOML file (`load_world`, `save_world`) and its hash.
- `scan`: a waste surface from a mesh or a point cloud.
- `impact`: what a change of the contents does to a trained table (`table_impact`).

Start reading at `file`'s docstring (the file format), then `World`.
"""

from emma.world.file import World, load_world, save_world
from emma.world.impact import table_impact

__all__ = ["World", "load_world", "save_world", "table_impact"]
