"""Multi-floor topology: stair candidates, the floor graph and cross-floor traversal.

DESIGN.md section 4.6. :func:`stair_candidates` finds stairs the robot can climb,
:class:`FloorGraph` remembers floors and the stairs between them (and archives every floor's
map), and :class:`CrossFloorPlanner` drives the robot from one floor to another.
"""

from __future__ import annotations

from zonda.topology._cross_floor import (
    CrossFloorCommand,
    CrossFloorOutcome,
    CrossFloorPhase,
    CrossFloorPlanner,
    resolve_floor_answer,
    stair_traversal_path,
)
from zonda.topology._graph import ArchivableMap, FloorGraph, StairEdge
from zonda.topology._stairs import StairRegion, stair_candidates

__all__ = [
    "ArchivableMap",
    "CrossFloorCommand",
    "CrossFloorOutcome",
    "CrossFloorPhase",
    "CrossFloorPlanner",
    "FloorGraph",
    "StairEdge",
    "StairRegion",
    "resolve_floor_answer",
    "stair_candidates",
    "stair_traversal_path",
]
