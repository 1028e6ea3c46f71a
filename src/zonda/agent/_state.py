"""The agent's modes, events and the read-only state snapshot it exposes."""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from zonda._typing import FloatArray, IntArray

__all__ = ["AgentEvent", "AgentState", "Mode"]


class Mode(enum.Enum):
    """What the agent is doing (DESIGN.md section 3).

    ``INITIAL_SPIN -> EXPLORE | APPROACH -> VERIFY -> STOP``; ``EXPLORE`` with no frontier left
    goes to ``CROSS_FLOOR``, which returns to ``INITIAL_SPIN`` on a new floor.
    """

    INITIAL_SPIN = "initial_spin"
    EXPLORE = "explore"
    APPROACH = "approach"
    VERIFY = "verify"
    CROSS_FLOOR = "cross_floor"
    STOP = "stop"


@dataclass(frozen=True)
class AgentEvent:
    """Something worth telling a user: a mode change, a floor change, a verdict, a failure.

    Attributes
    ----------
    step : int
        The agent step (1 is the first call of :meth:`ZondaAgent.step` after ``reset``).
    kind : str
        One of ``"mode"``, ``"floor"``, ``"verdict"``, ``"candidate"``, ``"model_failure"``,
        ``"stuck"``, ``"wait"``, ``"yield"``, ``"plan"``, ``"pose_jump"``, ``"stop"``.
    message : str
        Human-readable detail.
    data : mapping
        Machine-readable detail (ids, verdicts, floors).
    """

    step: int
    kind: str
    message: str
    data: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class AgentState:
    """A snapshot of what the agent knows and intends, for display and debugging.

    Arrays are the agent's own (read them, do not modify them).

    Attributes
    ----------
    mode : Mode
    step : int
        Steps taken since ``reset``.
    target : str or None
    room : str or None
        The room prior's answer for the target (None when it failed).
    floor_id : int or None
        Active floor's id in the floor graph.
    floor_map : FloorMap or None
        The active floor's map (object, semantic, traversable).
    floor_graph : FloorGraph
        Every floor seen and the stairs between them.
    goal_rc : tuple of int or None
        The current navigation goal cell on the active map.
    path_rc : numpy.ndarray of shape (M, 2) or None
        The current planned path.
    exploration : object or None
        The last exploration plan (frontiers, blocks with scores, queue).
    tracks : tuple
        Confirmed and tentative pedestrian tracks.
    predictions : numpy.ndarray of shape (N, P, 2) or None
        Predicted positions of confirmed tracks at the configured horizons.
    candidate_id : int or None
        The object instance being approached or verified.
    events : tuple of AgentEvent
        Every event since ``reset``.
    timing_ms : mapping of str to float
        Per-module wall time of the last step (perception, tracking, mapping, planning, ...).
    stop_reason : str or None
        Why the agent stopped (``"target verified"``, ``"gave up: ..."``).
    model_failures : mapping of str to int
        Failed model calls per model.
    """

    mode: Mode
    step: int
    target: str | None
    room: str | None
    floor_id: int | None
    floor_map: Any
    floor_graph: Any
    goal_rc: tuple[int, int] | None
    path_rc: IntArray | None
    exploration: Any
    tracks: tuple[Any, ...]
    predictions: FloatArray | None
    candidate_id: int | None
    events: tuple[AgentEvent, ...]
    timing_ms: Mapping[str, float]
    stop_reason: str | None
    model_failures: Mapping[str, int]
