"""Rigid terrain boxes (stairs, platforms) and the terrain height under points and footprints.

The terrain is the ground half-space z <= 0 plus boxes fixed to the world,
each turned by a yaw about +z (so its top is level). The terrain height at a
point (x, y) is the highest top of the boxes whose footprint holds the point,
or 0 (the ground) if there is none. World frame, metres, radians.

The MPC moves steps in x, y and yaw but keeps each step's planned height, so
a step's sole must stay on one level patch for every adjustment the MPC may
make: `footprint_heights` with the sole grown by that margin checks it.
"""

from __future__ import annotations

import dataclasses as dc
import math
from collections.abc import Sequence

import numpy as np

from drake_dcm.geometry import rot2
from drake_dcm.validation import ConfigError, check_range

GROUND_HEIGHT = 0.0  # m: top of the ground half-space
MAX_TERRAIN_EXTENT = 100.0  #: m: how far from the world origin a box's centre may be
MAX_TERRAIN_HEIGHT = 10.0  #: m: how far above or below the ground a box's centre and top may be


@dc.dataclass
class TerrainBox:
    """A box fixed to the world: centre (m, world), size (m) along its own x, y, z, yaw (rad)
    about +z, and its Coulomb friction coefficient (static = dynamic)."""

    center: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.05])
    size: list[float] = dc.field(default_factory=lambda: [1.0, 1.0, 0.1])
    yaw: float = 0.0
    friction: float = 1.0

    def validate(self, name: str = "terrain_box") -> None:
        for field in ("center", "size"):
            if len(getattr(self, field)) != 3:
                raise ConfigError(f"{name}.{field} has {len(getattr(self, field))} entries: "
                                  "must have 3")
        for i, c in enumerate(self.center):
            limit = MAX_TERRAIN_HEIGHT if i == 2 else MAX_TERRAIN_EXTENT
            check_range(f"{name}.center[{i}]", c, -limit, limit, unit="m")
        for i, s in enumerate(self.size):
            limit = 2 * MAX_TERRAIN_HEIGHT if i == 2 else 2 * MAX_TERRAIN_EXTENT
            check_range(f"{name}.size[{i}]", s, 0.0, limit, lo_open=True, unit="m")
        check_range(f"{name}: top (center[2] + size[2]/2)", self.top, -MAX_TERRAIN_HEIGHT,
                    MAX_TERRAIN_HEIGHT, unit="m")
        check_range(f"{name}.yaw", self.yaw, -2 * math.pi, 2 * math.pi, unit="rad")
        check_range(f"{name}.friction", self.friction, 0.0, 3.0, lo_open=True)

    @property
    def top(self) -> float:
        """Height of the top face (m)."""
        return float(self.center[2] + 0.5 * self.size[2])

    def holds(self, xy: np.ndarray) -> np.ndarray:
        """Whether each point of xy (K, 2) lies on the footprint (boundary included)."""
        d = np.atleast_2d(xy) - np.asarray(self.center[:2])
        along, across = (d @ rot2(self.yaw)).T  # in the box's frame
        return ((np.abs(along) <= 0.5 * self.size[0] + 1e-12)
                & (np.abs(across) <= 0.5 * self.size[1] + 1e-12))


def validate_terrain(boxes: Sequence[TerrainBox], name: str = "terrain") -> None:
    for i, box in enumerate(boxes):
        box.validate(f"{name}[{i}]")


def terrain_height(boxes: Sequence[TerrainBox], xy: np.ndarray) -> np.ndarray:
    """Terrain height (m) at each point of xy (K, 2), or a float for one point (2,)."""
    xy = np.asarray(xy, dtype=float)
    height = np.full(len(np.atleast_2d(xy)), GROUND_HEIGHT)
    for box in boxes:
        height = np.where(box.holds(xy), np.maximum(height, box.top), height)
    return float(height[0]) if xy.ndim == 1 else height


def footprint_heights(boxes: Sequence[TerrainBox], xy: np.ndarray, yaw: float,
                      half_size: tuple[float, float], samples: int = 9) -> tuple[float, float]:
    """Lowest and highest terrain height (m) under a rectangle centred at xy with yaw (rad)
    and half length and width `half_size` (m), sampled on a `samples` x `samples` grid
    (edges included; terrain narrower than the grid spacing can slip between samples)."""
    u = np.linspace(-1.0, 1.0, samples)
    local = np.stack(np.meshgrid(u * half_size[0], u * half_size[1]), axis=-1).reshape(-1, 2)
    h = terrain_height(boxes, np.asarray(xy, dtype=float) + local @ rot2(yaw).T)
    return float(h.min()), float(h.max())
