"""Terrain: the ground under both plants, its collision boxes and its command-line specs.

- `base`: the `Terrain` interface, `TerrainBox`, `Flat`, `Slope`, the shared constants;
- `profile`: `Profile` (height along one direction, with risers) and its kinds `Ramp`,
  `Step`, `Steps`, `Trench`;
- `patches`: `SideSlope`, `Tiles`;
- `spec`: `terrain_from_spec` and `TERRAIN_SPEC_HELP` (the ``--terrain`` grammar).

One implementation per geometric idea. Imports: numpy.
"""

from biped_drake.model.terrain.base import (
    BOX_DEPTH,
    EXTENT,
    PHI_EXACT,
    START_X,
    TILES_HALF_WIDTH,
    TILES_LENGTH,
    Flat,
    Slope,
    Terrain,
    TerrainBox,
)
from biped_drake.model.terrain.patches import SideSlope, Tiles
from biped_drake.model.terrain.profile import Profile, Ramp, Step, Steps, Trench
from biped_drake.model.terrain.spec import TERRAIN_SPEC_HELP, terrain_from_spec

__all__ = [
    "BOX_DEPTH",
    "EXTENT",
    "PHI_EXACT",
    "START_X",
    "TERRAIN_SPEC_HELP",
    "TILES_HALF_WIDTH",
    "TILES_LENGTH",
    "Flat",
    "Profile",
    "Ramp",
    "SideSlope",
    "Slope",
    "Step",
    "Steps",
    "Terrain",
    "TerrainBox",
    "Tiles",
    "Trench",
    "terrain_from_spec",
]
