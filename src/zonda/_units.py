"""The unit of every numeric configuration field, for ``zonda config`` and the reference.

A field's unit comes from its name where the name carries one (``resolution_m`` is metres,
``dt_s`` seconds, ``v_limits_mps`` metres per second), else from the table below, else from its
type: a count for integers, ``dimensionless`` for other numbers (weights, scores, confidences,
ratios). Booleans and strings have no unit.
"""

from __future__ import annotations

import types
import typing
from typing import Any

from pydantic import BaseModel

__all__ = ["field_unit", "field_units"]

# name suffix -> unit, longest suffixes first
_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_per_m", "1/m"),
    ("_mps2", "m/s^2"),
    ("_radps", "rad/s"),
    ("_mps", "m/s"),
    ("_m2", "m^2"),
    ("_rad", "rad"),
    ("_steps", "steps"),
    ("_cells", "cells"),
    ("_px", "px"),
    ("_m", "m"),
    ("_s", "s"),
)

# fields whose name carries no unit
_NAMED: dict[str, str] = {
    "depth_stride": "pixels",
    "panorama_turns": "turns",
    "initial_spin_turns": "turns",
    "max_landings": "landings",
    "max_probes": "probes",
    "num_samples": "samples",
    "views_per_band": "views",
    "max_total_views": "views",
    "confirm_hits": "hits",
    "max_stuck_replans": "re-plans",
    "frontier_rechecks": "re-checks",
    "block_min_samples": "frontiers",
    "max_rollout_states": "rollout states",
    "max_path_field_values": "values",
    "max_path_points": "points",
    "noise_std": "m/s, rad/s",
    "temperature": "cost units",
    "stuck_recover_streak": "steps",
    "switch_margin": "score units",
    "explore_retries": "plans",
    "level_places": "places",
    "pose_jump_steps": "forward steps",
}

_NUMERIC = (int, float)


def _base_types(annotation: Any) -> set[type]:
    """The plain types an annotation admits (``float | None`` -> {float, NoneType})."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        out: set[type] = set()
        for arg in typing.get_args(annotation):
            out |= _base_types(arg)
        return out
    if origin is tuple:
        out = set()
        for arg in typing.get_args(annotation):
            if arg is not Ellipsis:
                out |= _base_types(arg)
        return out
    if origin is typing.Literal:
        return {type(v) for v in typing.get_args(annotation)}
    return {annotation} if isinstance(annotation, type) else set()


def field_unit(model: type[BaseModel], name: str) -> str | None:
    """The unit of field ``name`` of configuration section ``model``; None for non-numbers.

    Examples
    --------
    >>> from zonda.config import ExplorationConfig, TrackingConfig
    >>> field_unit(TrackingConfig, "gate_m"), field_unit(ExplorationConfig, "w1")
    ('m', 'dimensionless')
    >>> field_unit(TrackingConfig, "enable") is None
    True
    """
    info = model.model_fields[name]
    kinds = _base_types(info.annotation)
    if bool in kinds or not kinds & set(_NUMERIC):
        return None
    if name in _NAMED:
        return _NAMED[name]
    for suffix, unit in _SUFFIXES:
        if name.endswith(suffix):
            return unit
    if float not in kinds:
        return "count"
    return "dimensionless"


def field_units(model: type[BaseModel], prefix: str = "") -> dict[str, str]:
    """Dotted field path -> unit for every numeric field of ``model`` and its sections.

    Examples
    --------
    >>> from zonda.config import ZondaConfig
    >>> units = field_units(ZondaConfig)
    >>> units["tracking.gate_m"], units["control.mppi.gamma"]
    ('m', 'dimensionless')
    """
    out: dict[str, str] = {}
    for name, info in model.model_fields.items():
        path = f"{prefix}{name}"
        annotation = info.annotation
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            out.update(field_units(annotation, f"{path}."))
            continue
        unit = field_unit(model, name)
        if unit is not None:
            out[path] = unit
    return out
