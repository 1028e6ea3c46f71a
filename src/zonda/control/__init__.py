"""Paths and actions: exact grid search, discrete Habitat actions and the MPPI local planner.

Re-exports (each helper module adds its names here):
"""

from zonda.control._grid import (
    GeodesicField,
    GridPath,
    astar,
    geodesic_distances,
    geodesic_field,
    octile_distance,
    path_from_predecessors,
    path_length_m,
)
from zonda.io import load_movingai_map, load_movingai_scenarios, load_ros_occupancy_map

__all__: list[str] = [
    "GeodesicField",
    "GridPath",
    "astar",
    "geodesic_distances",
    "geodesic_field",
    "load_movingai_map",
    "load_movingai_scenarios",
    "load_ros_occupancy_map",
    "octile_distance",
    "path_from_predecessors",
    "path_length_m",
]
