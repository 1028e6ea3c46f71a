"""Paths and actions: exact grid search, discrete Habitat actions and the MPPI local planner.

Re-exports (each helper module adds its names here):
"""

__all__: list[str] = []
