"""Exploration planning: frontiers, geodesic DBSCAN blocks, block scores and the visit order.

The stateful :class:`ExplorationPlanner` calls the functions below once per planning step
(DESIGN.md 4.4); each of them can be used and tested alone.
"""

from zonda.frontiers._blocks import (
    BlockScores,
    block_distance_matrix,
    cluster_blocks,
    greedy_tsp_order,
    score_blocks,
    two_opt,
)
from zonda.frontiers._frontiers import (
    Frontiers,
    detect_frontiers,
    frontier_unknown_area,
    frontier_values,
)
from zonda.frontiers._planner import ExplorationPlan, ExplorationPlanner

__all__ = [
    "BlockScores",
    "ExplorationPlan",
    "ExplorationPlanner",
    "Frontiers",
    "block_distance_matrix",
    "cluster_blocks",
    "detect_frontiers",
    "frontier_unknown_area",
    "frontier_values",
    "greedy_tsp_order",
    "score_blocks",
    "two_opt",
]
