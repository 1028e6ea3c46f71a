"""Paths and actions: exact grid search, discrete Habitat actions and the MPPI local planner.

Re-exports (each helper module adds its names here):
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from zonda._lazy import lazy_exports

if TYPE_CHECKING:  # pragma: no cover
    from zonda.config import MPPIConfig
    from zonda.control._astar import astar
    from zonda.control._discrete import (
        StuckDetector,
        StuckStep,
        cell_ahead,
        is_stuck,
        lookahead_point,
        next_discrete_action,
        path_to_discrete_actions,
        project_on_path,
        step_is_free,
    )
    from zonda.control._grid import (
        GeodesicField,
        geodesic_distances,
        geodesic_distances_to,
        geodesic_field,
        geodesic_neighbour_graph,
        geodesic_pairwise,
        path_from_predecessors,
    )
    from zonda.control._gridpath import GridPath, octile_distance, path_length_m
    from zonda.control._mppi import MPPIController, MPPIResult
    from zonda.control._mppi_costs import COST_TERMS
    from zonda.control._mppi_fields import (
        ObstacleField,
        sample_grid_bilinear,
        signed_distance_field,
    )
    from zonda.control._mppi_people import interpolate_predictions
    from zonda.control._mppi_rollout import mppi_weights, rollout_unicycle
    from zonda.control._navigator import (
        MotionCheck,
        NavEvent,
        Navigator,
        PeopleLayers,
    )
    from zonda.io import load_movingai_map, load_movingai_scenarios, load_ros_occupancy_map

__all__ = [
    "COST_TERMS",
    "GeodesicField",
    "GridPath",
    "MPPIConfig",
    "MPPIController",
    "MPPIResult",
    "MotionCheck",
    "NavEvent",
    "Navigator",
    "ObstacleField",
    "PeopleLayers",
    "StuckDetector",
    "StuckStep",
    "astar",
    "cell_ahead",
    "geodesic_distances",
    "geodesic_distances_to",
    "geodesic_field",
    "geodesic_neighbour_graph",
    "geodesic_pairwise",
    "interpolate_predictions",
    "is_stuck",
    "load_movingai_map",
    "load_movingai_scenarios",
    "load_ros_occupancy_map",
    "lookahead_point",
    "mppi_weights",
    "next_discrete_action",
    "octile_distance",
    "path_from_predecessors",
    "path_length_m",
    "path_to_discrete_actions",
    "project_on_path",
    "rollout_unicycle",
    "sample_grid_bilinear",
    "signed_distance_field",
    "step_is_free",
]

# Where each name lives: the module is imported on first access (see zonda._lazy).
_WHERE: dict[str, str] = {
    "COST_TERMS": "zonda.control._mppi_costs",
    "GeodesicField": "zonda.control._grid",
    "GridPath": "zonda.control._gridpath",
    "MPPIConfig": "zonda.config",
    "MPPIController": "zonda.control._mppi",
    "MPPIResult": "zonda.control._mppi",
    "MotionCheck": "zonda.control._navigator",
    "NavEvent": "zonda.control._navigator",
    "Navigator": "zonda.control._navigator",
    "ObstacleField": "zonda.control._mppi_fields",
    "PeopleLayers": "zonda.control._navigator",
    "StuckDetector": "zonda.control._discrete",
    "StuckStep": "zonda.control._discrete",
    "astar": "zonda.control._astar",
    "cell_ahead": "zonda.control._discrete",
    "geodesic_distances": "zonda.control._grid",
    "geodesic_distances_to": "zonda.control._grid",
    "geodesic_field": "zonda.control._grid",
    "geodesic_neighbour_graph": "zonda.control._grid",
    "geodesic_pairwise": "zonda.control._grid",
    "interpolate_predictions": "zonda.control._mppi_people",
    "is_stuck": "zonda.control._discrete",
    "load_movingai_map": "zonda.io",
    "load_movingai_scenarios": "zonda.io",
    "load_ros_occupancy_map": "zonda.io",
    "lookahead_point": "zonda.control._discrete",
    "mppi_weights": "zonda.control._mppi_rollout",
    "next_discrete_action": "zonda.control._discrete",
    "octile_distance": "zonda.control._gridpath",
    "path_from_predecessors": "zonda.control._grid",
    "path_length_m": "zonda.control._gridpath",
    "path_to_discrete_actions": "zonda.control._discrete",
    "project_on_path": "zonda.control._discrete",
    "rollout_unicycle": "zonda.control._mppi_rollout",
    "sample_grid_bilinear": "zonda.control._mppi_fields",
    "signed_distance_field": "zonda.control._mppi_fields",
    "step_is_free": "zonda.control._discrete",
}

__getattr__, __dir__ = lazy_exports(__name__, _WHERE, globals())
