"""Rasterising positions into the dynamic obstacle layer, against a cell-by-cell reference."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec
from zonda.testing.strategies import grid_specs
from zonda.tracking import rasterize_prediction_layers, rasterize_predictions


def _reference(points, grid, radius):
    """Every cell whose square comes within ``radius`` of a point (all cells, all points)."""
    rows, cols = np.indices(grid.shape)
    cells = np.stack([rows.ravel(), cols.ravel()], axis=1)
    centres = grid.cell_to_world(cells)
    half = grid.resolution_m / 2
    out = np.zeros(rows.size, dtype=bool)
    for p in np.asarray(points).reshape(-1, 2):
        gap = np.maximum(np.abs(centres - p) - half, 0.0)
        out |= np.sum(gap**2, axis=1) <= radius**2
    return out.reshape(grid.shape)


@given(
    grid=grid_specs(),
    n=st.integers(0, 4),
    p=st.integers(1, 3),
    seed=st.integers(0, 2**32 - 1),
    inflation=st.floats(0.0, 1.0),
    person=st.floats(0.0, 0.5),
)
def test_layer_equals_the_cell_by_cell_reference(grid, n, p, seed, inflation, person):
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = grid.extent_xy
    margin = 1.0  # some discs lie partly or wholly outside the grid
    pts = np.stack(
        [
            rng.uniform(x0 - margin, x1 + margin, (n, p)),
            rng.uniform(y0 - margin, y1 + margin, (n, p)),
        ],
        axis=2,
    )
    layer = rasterize_predictions(pts, grid, inflation_m=inflation, person_radius_m=person)
    np.testing.assert_array_equal(layer, _reference(pts, grid, inflation + person))
    layers = rasterize_prediction_layers(pts, grid, inflation_m=inflation, person_radius_m=person)
    assert layers.shape == (p, *grid.shape)
    for k in range(p):
        np.testing.assert_array_equal(layers[k], _reference(pts[:, k], grid, inflation + person))
    np.testing.assert_array_equal(layers.any(axis=0), layer)


def test_zero_radius_marks_the_containing_cell():
    grid = GridSpec((0.0, 0.0), 0.1, (10, 10))
    layer = rasterize_predictions([[0.55, 0.32]], grid, inflation_m=0.0, person_radius_m=0.0)
    assert np.flatnonzero(layer).tolist() == [3 * 10 + 5]


def test_default_disc_spans_the_inflated_person():
    grid = GridSpec((-2.0, -2.0), 0.05, (80, 80))
    layer = rasterize_predictions([[0.0, 0.0]], grid)  # 0.25 m person + 0.5 m inflation
    row = layer[40]
    width_m = np.count_nonzero(row) * 0.05
    assert 1.5 <= width_m <= 1.5 + 2 * 0.05


def test_empty_and_outside_inputs_give_an_empty_layer():
    grid = GridSpec((0.0, 0.0), 0.1, (5, 5))
    assert not rasterize_predictions(np.zeros((0, 6, 2)), grid).any()
    assert rasterize_prediction_layers(np.zeros((0, 6, 2)), grid).shape == (6, 5, 5)
    assert not rasterize_predictions([[50.0, 50.0]], grid).any()


def test_large_inputs_are_processed_in_chunks_with_the_same_result():
    grid = GridSpec((0.0, 0.0), 0.02, (300, 300))
    rng = np.random.default_rng(2)
    pts = rng.uniform(0.0, 6.0, (400, 2))
    layer = rasterize_predictions(pts, grid, inflation_m=0.5, person_radius_m=0.25)
    np.testing.assert_array_equal(layer, _reference(pts, grid, 0.75))


def test_raster_errors():
    grid = GridSpec((0.0, 0.0), 0.1, (5, 5))
    with pytest.raises(InvalidInputError, match=r"predictions must have shape \(N, P, 2\) or"):
        rasterize_predictions([[[0.0, 0.0, 0.0]]], grid)
    with pytest.raises(InvalidInputError, match="predictions must be finite"):
        rasterize_predictions([[np.nan, 0.0]], grid)
    with pytest.raises(InvalidInputError, match=r"predictions must have 2 or 3 dimensions"):
        rasterize_predictions([0.0, 0.0], grid)
    with pytest.raises(InvalidInputError, match="grid must be a GridSpec, got tuple"):
        rasterize_predictions([[0.0, 0.0]], (5, 5))  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match=r"inflation_m must be >= 0, got -0\.1"):
        rasterize_prediction_layers([[[0.0, 0.0]]], grid, inflation_m=-0.1)
    with pytest.raises(InvalidInputError, match=r"person_radius_m must be >= 0, got -1\.0"):
        rasterize_predictions([[0.0, 0.0]], grid, person_radius_m=-1.0)
