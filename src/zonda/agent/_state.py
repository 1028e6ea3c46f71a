"""The agent's modes, events and the read-only state snapshot it exposes."""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from zonda._typing import BoolArray, FloatArray, IntArray

if TYPE_CHECKING:
    from zonda.control import MPPIResult
    from zonda.frontiers import ExplorationPlan
    from zonda.maps import FloorMap
    from zonda.topology import FloorGraph
    from zonda.tracking import Track
    from zonda.verify import Verification

__all__ = ["AgentEvent", "AgentState", "EventKind", "Mode", "StopReason"]


class Mode(enum.Enum):
    """What the agent is doing (see ``docs/method/agent.md``).

    ``INITIAL_SPIN -> EXPLORE | APPROACH -> VERIFY -> STOP``; ``EXPLORE`` with no frontier left
    goes to ``CROSS_FLOOR``, which returns to ``INITIAL_SPIN`` on a new floor.
    """

    INITIAL_SPIN = "initial_spin"
    EXPLORE = "explore"
    APPROACH = "approach"
    VERIFY = "verify"
    CROSS_FLOOR = "cross_floor"
    STOP = "stop"


class EventKind(enum.StrEnum):
    """What an [`AgentEvent`][zonda.agent.AgentEvent] reports; the value is the plain string JSON
    and logs show."""

    MODE = "mode"
    """A mode change (or the start of an episode)."""
    FLOOR = "floor"
    """A floor was started, reached or walked onto."""
    VERDICT = "verdict"
    """The verifier accepted or rejected a candidate."""
    CANDIDATE = "candidate"
    """An object instance became the candidate."""
    MODEL_FAILURE = "model_failure"
    """A model call failed (or the clock went backwards); the agent carried on."""
    STUCK = "stuck"
    """A forward step barely moved."""
    WAIT = "wait"
    """People block every path: the robot waits."""
    YIELD = "yield"
    """A person on a collision course: the robot steps aside."""
    PLAN = "plan"
    """A planning rule fired (re-checks, tight planning, stair looks, forgotten cells)."""
    POSE_JUMP = "pose_jump"
    """The pose moved farther than any step can: the plans are dropped."""
    STOP = "stop"
    """The agent stopped."""


class StopReason(enum.StrEnum):
    """Why the agent stopped; `AgentState.stop_reason` starts with the value."""

    TARGET_VERIFIED = "target verified"
    """The verifier accepted the candidate."""
    TARGET_REACHED = "target reached"
    """At a candidate with ``verify.mode == "none"``."""
    GAVE_UP = "gave up"
    """Nothing left to try: stuck too often, the floors explored, no usable stairs."""


@dataclass(frozen=True)
class AgentEvent:
    """Something worth telling a user: a mode change, a floor change, a verdict, a failure.

    Attributes
    ----------
    step : int
        The agent step (1 is the first call of [`ZondaAgent.step`][zonda.agent.ZondaAgent.step]
        after ``reset``).
    kind : EventKind
        What happened (a string enum: ``"mode"``, ``"floor"``, ``"verdict"``, ...).
    message : str
        Human-readable detail.
    data : mapping
        Machine-readable detail (ids, verdicts, floors).
    """

    step: int
    kind: EventKind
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
    exploration : ExplorationPlan or None
        The last exploration plan (frontiers, blocks with scores, queue).
    tracks : tuple of Track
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
        Why the agent stopped, in words (``"target verified (candidate #3)"``,
        ``"gave up: ..."``); it starts with `stop_kind`'s value.
    model_failures : mapping of str to int
        Failed model calls per model.
    stop_kind : StopReason or None
        Why the agent stopped, as an enum (``None`` while it runs).
    dynamic : numpy.ndarray of shape (R, C), bool, or None
        The inflated dynamic layer: cells the confirmed tracks' predictions cover (None
        without confirmed tracks).
    candidates : tuple of int
        Object instances of the active map that are candidates now (the target's label,
        confident enough, not rejected or given up), most confident first.
    mppi : MPPIResult or None
        This step's MPPI step (continuous control), with the sampled rollouts when
        ``navigator.keep_rollouts`` is set; None when no MPPI step ran.
    verification : Verification or None
        The last verification of the episode: the instance (an id of the map it was made
        on), the views sent and the verdict.
    """

    mode: Mode
    step: int
    target: str | None
    room: str | None
    floor_id: int | None
    floor_map: FloorMap | None
    floor_graph: FloorGraph
    goal_rc: tuple[int, int] | None
    path_rc: IntArray | None
    exploration: ExplorationPlan | None
    tracks: tuple[Track, ...]
    predictions: FloatArray | None
    candidate_id: int | None
    events: tuple[AgentEvent, ...]
    timing_ms: Mapping[str, float]
    stop_reason: str | None
    model_failures: Mapping[str, int]
    stop_kind: StopReason | None = None
    dynamic: BoolArray | None = None
    candidates: tuple[int, ...] = ()
    mppi: MPPIResult | None = None
    verification: Verification | None = None
