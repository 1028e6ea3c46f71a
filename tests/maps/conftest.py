"""Fixtures of the map tests: the PNG reader and synthetic scene helpers as modules."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import pytest

_HERE = Path(__file__).resolve().parent


def _load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"zonda_tests_maps_{name}", _HERE / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_SCENES = _load("_scenes")
_PNG = _load("_png")


@pytest.fixture(scope="session")
def scenes() -> ModuleType:
    """tests/maps/_scenes.py: point sets with known answers and a box ray caster."""
    return _SCENES


@pytest.fixture(scope="session")
def png() -> ModuleType:
    """tests/maps/_png.py: a minimal PNG reader."""
    return _PNG
