"""The ZONDA agent: every part wired into one step function (see ``docs/method/agent.md``).

[`ZondaAgent`][zonda.agent.ZondaAgent] turns observations into actions;
[`AgentState`][zonda.agent.AgentState] is its read-only
snapshot for display and debugging; [`Mode`][zonda.agent.Mode] and
[`AgentEvent`][zonda.agent.AgentEvent] describe what it is
doing and what happened.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from zonda._lazy import lazy_exports

if TYPE_CHECKING:  # pragma: no cover
    from zonda.agent._agent import ZondaAgent
    from zonda.agent._models import ModelGuard, embed_texts, image_similarities, image_similarity
    from zonda.agent._state import AgentEvent, AgentState, EventKind, Mode, StopReason

__all__ = [
    "AgentEvent",
    "AgentState",
    "EventKind",
    "Mode",
    "ModelGuard",
    "StopReason",
    "ZondaAgent",
    "embed_texts",
    "image_similarities",
    "image_similarity",
]

# Where each name lives: the module is imported on first access (see zonda._lazy).
_WHERE: dict[str, str] = {
    "AgentEvent": "zonda.agent._state",
    "AgentState": "zonda.agent._state",
    "EventKind": "zonda.agent._state",
    "Mode": "zonda.agent._state",
    "ModelGuard": "zonda.agent._models",
    "StopReason": "zonda.agent._state",
    "ZondaAgent": "zonda.agent._agent",
    "embed_texts": "zonda.agent._models",
    "image_similarities": "zonda.agent._models",
    "image_similarity": "zonda.agent._models",
}

__getattr__, __dir__ = lazy_exports(__name__, _WHERE, globals())
