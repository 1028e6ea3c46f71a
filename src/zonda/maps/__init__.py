"""The Object-Semantic-Traversable map of one floor (see ``docs/method/maps.md``).

- [`ObjectMap`][zonda.maps.ObjectMap]: sparse voxel store of per-class detection evidence, its
bird's-eye label
  and confidence grids and stable object instances.
- [`SemanticMap`][zonda.maps.SemanticMap]: EMA heat map of image-text similarity over the cells in
view.
- [`TraversableMap`][zonda.maps.TraversableMap]: ground height after overhead removal, 8-neighbour
height difference,
  traversable / obstacle / observed masks and the robot-radius planning mask.
- [`FloorMap`][zonda.maps.FloorMap]: the three on one grid with a base height; ``integrate`` does
the whole
  per-frame update; ``save`` / ``load`` round-trip losslessly through ``.npz``.
- [`FloorOverlays`][zonda.maps.FloorOverlays]: per-map layers a robot learns beside the camera
(stuck marks, the
  assumed-free near field, walked stairwells, inspected stair evidence, people's trail) and
  the planning mask over map and layers.

See ``docs/method/maps.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from zonda._lazy import lazy_exports

if TYPE_CHECKING:  # pragma: no cover
    from zonda.maps._common import IntegrationStats
    from zonda.maps._detection_confidence import (
        detection_confidence,
        distance_factor,
        fov_factor,
    )
    from zonda.maps._floor_map import FloorMap
    from zonda.maps._object_instances import ObjectInstance
    from zonda.maps._object_map import ObjectMap
    from zonda.maps._overlays import (
        FloorOverlays,
        OverlayName,
        dilate_local,
        disc_cells,
        off_floor_height,
        robot_cell,
    )
    from zonda.maps._semantic_map import SemanticMap, fov_weight, visible_cells
    from zonda.maps._traversable_map import (
        TraversableMap,
        disk_offsets,
        height_difference,
        merge_column_segments,
        planning_mask,
    )

__all__ = [
    "FloorMap",
    "FloorOverlays",
    "IntegrationStats",
    "ObjectInstance",
    "ObjectMap",
    "OverlayName",
    "SemanticMap",
    "TraversableMap",
    "detection_confidence",
    "dilate_local",
    "disc_cells",
    "disk_offsets",
    "distance_factor",
    "fov_factor",
    "fov_weight",
    "height_difference",
    "merge_column_segments",
    "off_floor_height",
    "planning_mask",
    "robot_cell",
    "visible_cells",
]

# Where each name lives: the module is imported on first access (see zonda._lazy).
_WHERE: dict[str, str] = {
    "FloorMap": "zonda.maps._floor_map",
    "FloorOverlays": "zonda.maps._overlays",
    "IntegrationStats": "zonda.maps._common",
    "ObjectInstance": "zonda.maps._object_instances",
    "ObjectMap": "zonda.maps._object_map",
    "OverlayName": "zonda.maps._overlays",
    "SemanticMap": "zonda.maps._semantic_map",
    "TraversableMap": "zonda.maps._traversable_map",
    "detection_confidence": "zonda.maps._detection_confidence",
    "dilate_local": "zonda.maps._overlays",
    "disc_cells": "zonda.maps._overlays",
    "disk_offsets": "zonda.maps._traversable_map",
    "distance_factor": "zonda.maps._detection_confidence",
    "fov_factor": "zonda.maps._detection_confidence",
    "fov_weight": "zonda.maps._semantic_map",
    "height_difference": "zonda.maps._traversable_map",
    "merge_column_segments": "zonda.maps._traversable_map",
    "off_floor_height": "zonda.maps._overlays",
    "planning_mask": "zonda.maps._traversable_map",
    "robot_cell": "zonda.maps._overlays",
    "visible_cells": "zonda.maps._semantic_map",
}

__getattr__, __dir__ = lazy_exports(__name__, _WHERE, globals())
