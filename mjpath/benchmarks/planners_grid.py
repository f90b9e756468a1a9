"""Grid-planner benchmark: our A* vs scipy Dijkstra vs networkx A*, plus a 3-D lattice.

    python -m scripts.benchmarks.planners_grid      (from the repository root)
    mjpath bench planners_grid [--json F]

MovingAI ``AcrosstheCape`` (768x768, 2940 queries; 8-connected, sqrt(2) diagonals,
no corner cutting): ours on every query (ALT, 8 landmarks; preprocessing reported
separately), plain A* on every 10th query, full single-source
``scipy.sparse.csgraph.dijkstra`` on 30 queries and ``networkx.astar_path`` (octile
heuristic) on 5, all on the same graph and checked against the file's lengths.
3-D: a 31^3 lattice (0.1 m cells) with a 1.5 m (15-cell) cube in the middle; A*
detour queries across the cube, 26- and 6-connected. JIT loading is done before
any timing (``planners.astar.warm_up``).

The map comes from ``tests/data/movingai`` of a checkout or ``$MJPATH_DATA/movingai``
(:func:`sim.core.paths.external_data_dir`); without it (an installed wheel) the MovingAI
part is skipped with one line saying where to put the files, and the 3-D part runs.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from planners.astar import GridSearch, warm_up
from planners.movingai import make_search, read_map, read_scenario, solve_scenario, summarize
from sim.core.paths import external_data_file

MAP = "AcrosstheCape.map"
TARGETS = {"median_ms": 10.0, "total_s": 60.0, "lattice_ms": 2.0}


def grid_graph_8(occupancy: np.ndarray) -> sp.csr_matrix:
    """8-connected no-corner-cutting grid graph over all cells (row-major ids)."""
    h, w = occupancy.shape
    free = np.pad(~occupancy, 1, constant_values=False)
    ids = np.arange(h * w).reshape(h, w)
    rows, cols, vals = [], [], []
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == dc == 0:
                continue
            ok = free[1:-1, 1:-1] & free[1 + dr : h + 1 + dr, 1 + dc : w + 1 + dc]
            if dr and dc:  # both orthogonal neighbours must be free
                ok &= free[1 + dr : h + 1 + dr, 1:-1] & free[1:-1, 1 + dc : w + 1 + dc]
            r, c = np.nonzero(ok)
            rows.append(ids[r, c])
            cols.append(ids[r + dr, c + dc])
            vals.append(np.full(len(r), math.sqrt(2.0) if dr and dc else 1.0))
    n = h * w
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    )


def _ms(values: list[float]) -> float:
    return float(np.median(values) * 1e3)


def movingai_files(name: str = MAP) -> tuple[Path, Path] | None:
    """The map and its scenario file, or None when either is not there."""
    grid, scen = external_data_file(f"movingai/{name}"), external_data_file(f"movingai/{name}.scen")
    return (grid, scen) if grid is not None and scen is not None else None


def movingai_benchmark(name: str = MAP) -> dict[str, Any]:
    """Every query of ``name`` by our A* (ALT and plain), SciPy and networkx, or
    ``{"map": name, "skipped": why}`` when the files are not found."""
    files = movingai_files(name)
    if files is None:
        return {
            "map": name,
            "skipped": f"movingai/{name}(.scen) not found: run from a checkout (tests/data) "
            "or set MJPATH_DATA to a folder holding movingai/",
        }
    grid = read_map(files[0])
    queries = read_scenario(files[1])
    search = make_search(grid)
    results = solve_scenario(grid, queries, search=search)
    ours = summarize(results, preprocess_s=search.preprocess_s)

    plain_q = queries[::10]
    plain = summarize(solve_scenario(grid, plain_q, landmarks=0))

    w = grid.width
    graph = grid_graph_8(grid.occupancy)
    times, bad = [], 0
    for q in queries[:: len(queries) // 30][:30]:
        t0 = time.perf_counter()
        dist = dijkstra(graph, indices=q.start_y * w + q.start_x)
        times.append(time.perf_counter() - t0)
        bad += not math.isclose(dist[q.goal_y * w + q.goal_x], q.optimal_length, rel_tol=1e-5)
    scipy_res = {"queries": len(times), "median_ms": _ms(times), "mismatches": bad}

    g = nx.from_scipy_sparse_array(graph)

    def octile(a: int, b: int) -> float:
        dy, dx = abs(a // w - b // w), abs(a % w - b % w)
        return max(dx, dy) + (math.sqrt(2.0) - 1.0) * min(dx, dy)

    times, bad = [], 0
    for q in queries[:: len(queries) // 5][:5]:
        s, t = q.start_y * w + q.start_x, q.goal_y * w + q.goal_x
        t0 = time.perf_counter()
        path = nx.astar_path(g, s, t, heuristic=octile, weight="weight")
        times.append(time.perf_counter() - t0)
        length = nx.path_weight(g, path, weight="weight")
        bad += not math.isclose(length, q.optimal_length, rel_tol=1e-5)
    nx_res = {"queries": len(times), "median_ms": _ms(times), "mismatches": bad}
    return {
        "map": name,
        "ours_alt8": ours,
        "ours_plain_astar": {k: plain[k] for k in ("queries", "mismatches", "median_ms", "p99_ms")},
        "scipy_dijkstra_full": scipy_res,
        "networkx_astar": nx_res,
    }


def lattice_benchmark(n: int = 31, cube: int = 15, repeats: int = 5) -> dict[str, Any]:
    occ = np.zeros((n, n, n), bool)
    lo = (n - cube) // 2
    occ[lo : lo + cube, lo : lo + cube, lo : lo + cube] = True
    mid, last = n // 2, n - 1
    queries = [
        ((mid, mid, 0), (mid, mid, last)),
        ((0, mid, mid), (last, mid, mid)),
        ((mid, 0, mid), (mid, last, mid)),
        ((lo - 1, lo - 1, 0), (lo + cube, lo + cube, last)),
        ((0, 0, 0), (last, last, last)),
    ]
    out: dict[str, Any] = {"shape": [n, n, n], "cube_cells": cube, "queries": len(queries)}
    for conn in (26, 6):
        search = GridSearch(occ, connectivity=conn)
        best = []
        for s, t in queries:
            runs = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                res = search.plan(s, t)
                runs.append(time.perf_counter() - t0)
            assert res.success
            best.append(min(runs))
        out[f"conn{conn}"] = {
            "median_ms": _ms(best),
            "max_ms": float(max(best) * 1e3),
            "per_query_ms": [round(b * 1e3, 4) for b in best],
        }
    return out


def run(name: str = MAP, n: int = 31, cube: int = 15, repeats: int = 5) -> dict[str, Any]:
    """Run both benchmarks; returns the numbers (also printed by :func:`main`)."""
    warm_up()
    return {"movingai": movingai_benchmark(name), "lattice3d": lattice_benchmark(n, cube, repeats)}


def _movingai_lines(m: dict[str, Any]) -> list[str]:
    if "skipped" in m:
        return [f"MovingAI {m['map']}: skipped, {m['skipped']}"]
    o, p = m["ours_alt8"], m["ours_plain_astar"]
    lines = [
        f"MovingAI {m['map']} (8-conn, no corner cutting)",
        f"{'method':32s} {'queries':>7s} {'mism.':>5s} {'median ms':>10s} {'p99 ms':>9s} {'total s':>8s}",
        f"{'ours A*+ALT(8)':32s} {o['queries']:7d} {o['mismatches']:5d} {o['median_ms']:10.3f} "
        f"{o['p99_ms']:9.2f} {o['total_s']:8.2f}  (preprocess {o['preprocess_s']:.2f} s)",
        f"{'ours plain A*':32s} {p['queries']:7d} {p['mismatches']:5d} {p['median_ms']:10.3f} {p['p99_ms']:9.2f}",
    ]
    for key, label in (
        ("scipy_dijkstra_full", "scipy dijkstra (full 1-source)"),
        ("networkx_astar", "networkx astar_path"),
    ):
        r = m[key]
        lines.append(f"{label:32s} {r['queries']:7d} {r['mismatches']:5d} {r['median_ms']:10.3f}")
    return lines


def format_table(result: dict[str, Any]) -> str:
    m, lat = result["movingai"], result["lattice3d"]
    lines = _movingai_lines(m)
    lines.append(
        f"3-D lattice {lat['shape']} with a {lat['cube_cells']}-cell cube, {lat['queries']} detour queries"
    )
    for conn in (26, 6):
        r = lat[f"conn{conn}"]
        per = ", ".join(f"{x:.3f}" for x in r["per_query_ms"])
        lines.append(
            f"  A* {conn:2d}-connected: median {r['median_ms']:.3f} ms, max {r['max_ms']:.3f} ms [{per}]"
        )
    checks = {}
    if "skipped" not in m:
        o = m["ours_alt8"]
        checks["lengths exact"] = o["mismatches"] == 0
        checks[f"median <= {TARGETS['median_ms']} ms"] = o["median_ms"] <= TARGETS["median_ms"]
        checks[f"total <= {TARGETS['total_s']} s"] = o["total_s"] <= TARGETS["total_s"]
    checks[f"3-D queries <= {TARGETS['lattice_ms']} ms"] = all(
        lat[f"conn{c}"]["max_ms"] <= TARGETS["lattice_ms"] for c in (26, 6)
    )
    lines.append("targets: " + "; ".join(f"{k}: {'yes' if v else 'NO'}" for k, v in checks.items()))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Run, print the table, return the numbers (``mjpath bench planners_grid [options]``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--map", default=MAP,
                        help=f"MovingAI map beside its .scen (default {MAP}; arena.map is 49x49)")  # fmt: skip
    parser.add_argument("--lattice-n", type=int, default=31, help="3-D lattice side, cells")
    parser.add_argument(
        "--cube", type=int, default=15, help="side of the cube in its middle, cells"
    )
    parser.add_argument("--repeats", type=int, default=5, help="timings per 3-D query (best)")
    args = parser.parse_args([] if argv is None else argv)
    result = run(args.map, args.lattice_n, args.cube, args.repeats)
    print(format_table(result))
    return result


if __name__ == "__main__":
    main()
