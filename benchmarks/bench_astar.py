"""Exact octile A* (``zonda.control.astar``) against pyastar2d and networkx, in the same run.

Cases:
- the Moving AI benchmark maps in ``../shared/data/movingai_grids`` (every scenario);
- random grids with 20 % obstacles, 500 x 500 and 1000 x 1000, corner to corner.

zonda's ``astar`` is exact for the octile metric with no corner cutting (straight step 1,
diagonal sqrt(2), a diagonal needs both orthogonal neighbours free). **pyastar2d solves an easier
problem**: with ``allow_diagonal=True`` it cuts corners and costs a diagonal step like a straight
one, so its paths are not octile-optimal; its octile length is printed next to ours. networkx's
``astar_path`` on the same octile graph is the like-for-like (pure Python) baseline; it runs on the
Moving AI maps only (the random grids would take minutes).

Three zonda backends, the same exact result: ``scipy`` (default without numba; SciPy's
Dijkstra on the reduced costs of a cached CSR graph; "cold" includes building the graph, "warm"
reuses the graph cached for the same grid content, as the agent does when it runs geodesics and
A* on one map in one step), ``numba`` (optional ``pip install numba``; A* compiled on the grid
itself, no graph; ``backend="auto"`` takes it when numba is installed) and ``numpy`` (always
available; a vectorised wavefront on the grid itself, no graph, so cold and warm are the same).
The timed calls of the compared implementations are interleaved repeat by repeat, so load from
other jobs hits them alike.

Memory: the peak of ``tracemalloc`` (NumPy reports its array allocations to it) during one call,
per grid cell, on the 1000 x 1000 and 4000 x 4000 random grids (SciPy's arrays are traced too;
pyastar2d's C++ heap is not, so it has no memory column). The SciPy backend is skipped on the
4000 x 4000 grid: it would need over 4 GB.

Run: ``python benchmarks/bench_astar.py [repeats]`` (needs the ``bench`` extra for pyastar2d and
``numba`` for the second backend).
"""

from __future__ import annotations

import math
import os
import statistics
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

SQRT2 = math.sqrt(2.0)


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def median_times(fns: dict, repeats: int) -> tuple[dict[str, float], dict[str, float]]:
    """Median wall time of each function, the functions interleaved within every repeat.

    Also the median over repeats of each function's time divided by pyastar2d's in the same
    repeat (``"pya"``, when present): load from other jobs changes from one moment to the next,
    and a per-repeat ratio compares calls made moments apart.
    """
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    medians = {name: statistics.median(t) for name, t in times.items()}
    ratios = {
        name: statistics.median(a / b for a, b in zip(t, times["pya"], strict=True))
        if "pya" in times
        else math.nan
        for name, t in times.items()
    }
    return medians, ratios


def peak_bytes(fn) -> int:
    """Peak traced allocation (bytes) while ``fn`` runs, above what was allocated before."""
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        before = tracemalloc.get_traced_memory()[0]
        fn()
        return tracemalloc.get_traced_memory()[1] - before
    finally:
        tracemalloc.stop()


def import_time() -> float:
    code = (
        "import time; t = time.perf_counter(); import zonda.control; print(time.perf_counter() - t)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip())


def octile_graph(free: np.ndarray):
    import networkx as nx

    g = nx.Graph()
    rows, cols = free.shape
    for r, c in np.argwhere(free):
        for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
            rr, cc = r + dr, c + dc
            if 0 <= rr < rows and 0 <= cc < cols and free[rr, cc]:
                if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                    continue
                g.add_edge((int(r), int(c)), (int(rr), int(cc)), weight=SQRT2 if dr and dc else 1.0)
    return g


def main() -> None:
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    from zonda.control import (
        _astar,
        astar,
        load_movingai_map,
        load_movingai_scenarios,
        path_length_m,
    )
    from zonda.errors import NoPathError

    try:
        import pyastar2d
    except ImportError:  # pragma: no cover - optional
        pyastar2d = None
        print("pyastar2d not installed (pip install pyastar2d): its columns are skipped")
    import networkx as nx

    has_numba = _astar._numba_available()
    print(f"import zonda.control: {import_time() * 1000:.0f} ms (fresh interpreter)")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    if has_numba:
        t0 = time.perf_counter()
        astar(np.ones((3, 3), dtype=bool), (0, 0), (2, 2), backend="numba")
        print(
            f"numba backend: first call {(time.perf_counter() - t0) * 1e3:.0f} ms (import numba "
            "and compile, or load numba's on-disk cache)"
        )
    else:
        print("numba not installed (pip install numba): its columns are skipped")
    print()

    def solve_all(grid: np.ndarray, solvable: list, backend: str) -> list[float]:
        out = []
        for s in solvable:
            try:
                out.append(astar(grid, s.start_rc, s.goal_rc, backend=backend).length_m)
            except NoPathError:
                out.append(math.inf)
        return out

    here = Path(__file__).resolve()
    found = [
        parent / "shared" / "data"
        for parent in here.parents
        if (parent / "shared" / "data" / "README.md").exists()
    ]
    env = os.environ.get("ZONDA_SHARED_DATA")
    shared = (Path(env) if env else found[0] if found else here) / "movingai_grids"
    print("Moving AI maps: every scenario, total time over all of them (median of repeats)")
    print(
        f"{'map':10s} {'n':>5s} {'scipy ms':>9s} {'numba ms':>9s} {'numpy ms':>9s} "
        f"{'pyastar ms':>10s} {'scipy/pya':>9s} {'numba/pya':>9s} {'numpy/pya':>9s} "
        f"{'nx ms':>8s} {'max rel err':>11s} {'pya longer':>10s}"
    )
    for map_path in sorted(shared.glob("*.map")):
        grid = load_movingai_map(map_path)
        scen = [s for s in load_movingai_scenarios(map_path.with_suffix(".map.scen"))]
        solvable = [s for s in scen if s.optimal_length > 0 or s.start_rc == s.goal_rc]
        fns = {
            "scipy": lambda g=grid, s=solvable: solve_all(g, s, "scipy"),
            "numpy": lambda g=grid, s=solvable: solve_all(g, s, "numpy"),
        }
        if has_numba:
            fns["numba"] = lambda g=grid, s=solvable: solve_all(g, s, "numba")
        rel = 0.0
        lengths: list[float] = []
        for fn in fns.values():
            lengths = fn()
            rel = max(
                rel,
                *(
                    abs(a - s.optimal_length) / max(s.optimal_length, 1e-9)
                    for a, s in zip(lengths, solvable, strict=True)
                ),
            )
        longer = math.nan
        if pyastar2d is not None:
            weights = np.where(grid, 1.0, np.inf).astype(np.float32)

            def run_pya(
                weights: np.ndarray = weights,
                solvable: list = solvable,
            ) -> list[np.ndarray | None]:
                return [
                    pyastar2d.astar_path(weights, s.start_rc, s.goal_rc, allow_diagonal=True)
                    for s in solvable
                ]

            paths = run_pya()
            fns["pya"] = run_pya
            theirs = [path_length_m(p) if p is not None else math.inf for p in paths]
            longer = statistics.mean(
                t / a - 1.0
                for t, a in zip(theirs, lengths, strict=True)
                if a > 0 and math.isfinite(t)
            )
        t, ratio = median_times(fns, repeats)
        t_s, t_n, t_p = t["scipy"], t.get("numba", math.nan), t.get("pya", math.nan)
        t_w = t["numpy"]
        g = octile_graph(grid)
        sample = solvable[:: max(1, len(solvable) // 40)]

        def octile(a: tuple[int, int], b: tuple[int, int]) -> float:
            dr, dc = abs(a[0] - b[0]), abs(a[1] - b[1])
            return max(dr, dc) + (SQRT2 - 1) * min(dr, dc)

        def run_nx(g: object = g, sample: list = sample) -> None:
            for s in sample:
                nx.astar_path_length(
                    g,
                    s.start_rc,
                    s.goal_rc,
                    heuristic=octile,
                    weight="weight",
                )

        t_nx = median_time(run_nx, 1) * len(solvable) / len(sample)
        print(
            f"{map_path.stem:10s} {len(solvable):5d} {t_s * 1e3:9.1f} {t_n * 1e3:9.1f} "
            f"{t_w * 1e3:9.1f} {t_p * 1e3:10.1f} {ratio['scipy']:9.1f} "
            f"{ratio.get('numba', math.nan):9.1f} {ratio['numpy']:9.1f} "
            f"{t_nx * 1e3:8.0f} {rel:11.1e} "
            f"{longer * 100:9.2f}%"
        )
    print("  (ratios: medians of per-repeat ratios. pyastar2d: corner-cutting, unit-cost")
    print("   diagonals; 'pya longer' = mean octile length excess of its paths over the exact")
    print("   ones. nx = networkx astar, same metric as zonda, timed on a sample of scenarios and")
    print("   scaled to all; max rel err = largest relative difference of any zonda backend")
    print("   from the published optimal lengths.)")
    print()

    random_grids(repeats, has_numba, pyastar2d)


def random_grids(repeats: int, has_numba: bool, pyastar2d) -> None:
    """Time, ratio to pyastar2d and traced peak memory per cell on random 20 % obstacle grids."""
    from zonda.control import _grid, astar, path_length_m

    print("Random 20 % obstacle grids, corner to corner (ms, median of repeats)")
    print(
        f"{'size':>9s} {'scipy cold':>10s} {'scipy warm':>10s} {'numba':>7s} {'numpy':>7s} "
        f"{'pyastar':>7s} {'cold/pya':>8s} {'warm/pya':>8s} {'numba/pya':>9s} {'numpy/pya':>9s} "
        f"{'zonda len':>10s} {'pya len':>8s}"
    )
    memory: dict[int, dict[str, float]] = {}
    for n in (500, 1000, 4000):
        rng = np.random.default_rng(7)
        free = rng.random((n, n)) >= 0.2
        free[0, 0] = free[-1, -1] = True
        start, goal = (0, 0), (n - 1, n - 1)
        big = n * n  # max_cells: the 4000 x 4000 grid is over the default limit
        with_scipy = n <= 1000
        reps = repeats if n <= 1000 else max(1, repeats // 2)

        def run(backend: str, free: np.ndarray = free, big: int = big):
            return astar(
                free, (0, 0), (free.shape[0] - 1, free.shape[1] - 1), backend=backend, max_cells=big
            )

        def cold(free: np.ndarray = free) -> None:
            _grid._graph_cache.clear()
            run("scipy", free)

        ours = run("numpy").length_m
        fns = {"numpy": lambda: run("numpy")}
        t_cold = math.nan
        if with_scipy:
            t_cold = median_time(cold, reps)
            assert math.isclose(run("scipy").length_m, ours, rel_tol=1e-9)
            fns["warm"] = lambda: run("scipy")
        if has_numba:
            assert math.isclose(run("numba").length_m, ours, rel_tol=1e-9)
            fns["numba"] = lambda: run("numba")
        theirs = math.nan
        if pyastar2d is not None:
            weights = np.where(free, 1.0, np.inf).astype(np.float32)
            p = pyastar2d.astar_path(weights, start, goal, allow_diagonal=True)
            theirs = path_length_m(p) if p is not None else math.inf
            fns["pya"] = lambda w=weights, a=start, b=goal: pyastar2d.astar_path(
                w, a, b, allow_diagonal=True
            )
        t, ratio = median_times(fns, reps)
        t_p = t.get("pya", math.nan)
        print(
            f"{n:4d}x{n:<4d} {t_cold * 1e3:10.1f} {t.get('warm', math.nan) * 1e3:10.1f} "
            f"{t.get('numba', math.nan) * 1e3:7.1f} {t['numpy'] * 1e3:7.1f} {t_p * 1e3:7.1f} "
            f"{t_cold / t_p:8.1f} {ratio.get('warm', math.nan):8.1f} "
            f"{ratio.get('numba', math.nan):9.1f} {ratio['numpy']:9.1f} "
            f"{ours:10.2f} {theirs:8.2f}"
        )
        if n >= 1000:
            row = {"numpy": peak_bytes(lambda: run("numpy")) / free.size}
            if with_scipy:
                row["scipy cold"] = peak_bytes(cold) / free.size
            if has_numba:
                row["numba"] = peak_bytes(lambda: run("numba")) / free.size
            memory[n] = row
        del fns
    print("  (warm/pya, numba/pya and numpy/pya are medians of per-repeat ratios, cold/pya a ratio")
    print("   of medians. zonda len is the exact octile optimum, the same for every backend; pya")
    print("   len is the octile length of pyastar2d's path, which may cut corners: it is not a")
    print("   valid path under zonda's metric, and its search is easier: with unit-cost diagonals")
    print("   many paths tie at the Chebyshev heuristic, while the exact search must expand every")
    print("   cell with g + h below the optimum, about 285 000 cells on the 1000 x 1000 grid.)")
    print()
    print("Peak traced memory per grid cell during one call (bytes; tracemalloc)")
    print(f"{'size':>9s} {'scipy cold':>10s} {'numba':>7s} {'numpy':>7s}")
    for n, row in memory.items():
        print(
            f"{n:4d}x{n:<4d} {row.get('scipy cold', math.nan):10.1f} "
            f"{row.get('numba', math.nan):7.1f} {row['numpy']:7.1f}"
        )
    print("  (scipy is not run on 4000 x 4000: at 230 traced bytes per cell, more resident, it")
    print("   would need over 4 GB)")


if __name__ == "__main__":
    main()
