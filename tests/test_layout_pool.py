"""sim.uav.layout_pool: the vector env's bulk-built episodes are the single env's.

Two kinds of evidence. The mapping: env e's episodes after ``seed(e, s)`` are those of
``UavGridEnv.reset(seed=s)`` and unseeded resets, draw for draw (a builder that skips
every other draw has the same distribution, so only this test can catch it). The
distribution: 10k episodes drawn by the pool's streams against 10k seeded single-env
resets on other seeds, two-sample tests on obstacle centres, endpoints and shortest
paths (a builder whose centres sit one lattice cell off fails them).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from scipy import stats

import sim  # noqa: F401  (registers the ids)
from sim.core import lattice_graph
from sim.core.layouts import Layout, draw_obstacles
from sim.core.scene import Cylinder
from sim.envs.uav_grid import UavGridEnv
from sim.uav import layout_pool
from sim.uav.layout_pool import LayoutPool


def single_episodes(env: UavGridEnv, seed: int, count: int) -> list[tuple]:
    """(obstacles, start, goal, plus or None when kept, rng state) of ``count`` resets."""
    out = []
    for k in range(count):
        before = env.task.scene.obstacles
        env.reset(seed=seed if k == 0 else None)
        task = env.task
        kept = k > 0 and task.layout_uses > 1
        assert not kept or task.scene.obstacles == before
        plus = None if kept else task.plus.copy()
        out.append((task.scene.obstacles, task.scene.start, task.scene.goal, plus,
                    env.np_random.bit_generator.state))  # fmt: skip
    return out


def pool_episodes(pool: LayoutPool, seeds: list[int], count: int) -> list[list[tuple]]:
    """The same per env, every env stepping through its stream together (as autoresets do)."""
    n = len(seeds)
    for e, s in enumerate(seeds):
        pool.seed(e, s)
    out: list[list[tuple]] = [[] for _ in range(n)]
    current = [None] * n
    for _ in range(count):
        for e, ep in enumerate(pool.take(list(range(n)))):
            if ep.obstacles is not None:
                current[e] = ep.obstacles
            plus = None if ep.obstacles is None else ep.plus
            out[e].append(
                (current[e], ep.start, ep.goal, plus, pool.generator(e).bit_generator.state)
            )
    return out


def assert_same_episodes(got, expected):
    assert len(got) == len(expected)
    for k, (a, b) in enumerate(zip(got, expected, strict=True)):
        assert a[0] == b[0], f"episode {k}: obstacles"
        assert a[1:3] == b[1:3], f"episode {k}: endpoints"
        assert (a[3] is None) == (b[3] is None), f"episode {k}: kept layout"
        if a[3] is not None:
            assert np.array_equal(a[3], b[3]), f"episode {k}: edge table"
        assert a[4] == b[4], f"episode {k}: generator state"


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"layout_episodes": 3},
        {"delta": 0.1, "layout_episodes": 2},
        {"preset": "D3"},
        {"preset": "D1"},
    ],
)
def test_streams_are_the_single_envs_episodes(kwargs):
    kwargs = dict(kwargs)
    preset = kwargs.pop("preset", "D4")
    env = UavGridEnv(preset, **kwargs)
    count = 6 if kwargs.get("delta") == 0.1 else 14
    pool = LayoutPool(env.config, env.task.world.lattice, 5, depth=4)
    got = pool_episodes(pool, [40 + e for e in range(5)], count)
    for e in range(5):
        assert_same_episodes(got[e], single_episodes(env, 40 + e, count))
    assert pool.rounds < pool.layouts_built  # layouts were built several per round


def test_a_builder_that_skips_draws_is_caught(monkeypatch):
    """The sibling of the mapping test: every other obstacle draw thrown away."""
    env = UavGridEnv("D4")
    expected = single_episodes(env, 3, 6)

    def skipping(layout, cfg, rng):
        draw_obstacles(layout, cfg, rng)
        return draw_obstacles(layout, cfg, rng)

    monkeypatch.setattr(layout_pool, "draw_obstacles", skipping)
    got = pool_episodes(LayoutPool(env.config, env.task.world.lattice, 1), [3], 6)[0]
    with pytest.raises(AssertionError, match="obstacles"):
        assert_same_episodes(got, expected)


def test_a_reseed_drops_the_lookahead_and_repeats_the_stream():
    """What exact resume relies on: the same seeds give the same episodes, whatever was
    drawn ahead before them."""
    env = UavGridEnv("D4", layout_episodes=2)
    pool = LayoutPool(env.config, env.task.world.lattice, 3, depth=5)
    first = pool_episodes(pool, [7, 8, 9], 9)
    pool.take([0, 1, 2])  # draw further ahead, then reseed
    again = pool_episodes(pool, [7, 8, 9], 9)
    for a, b in zip(first, again, strict=True):
        assert_same_episodes(a, b)


def test_seeded_resets_build_only_what_they_use():
    """An evaluation seeds every trial: nothing is built ahead for it."""
    env = UavGridEnv("D4")
    pool = LayoutPool(env.config, env.task.world.lattice, 8, depth=8)
    for trial in range(5):
        for e in range(8):
            pool.seed(e, 100 * trial + e)
        pool.take(list(range(8)))
    assert pool.layouts_built >= 40 and pool.rounds <= pool.layouts_built / 4
    assert pool.layouts_built - 40 < 5  # only redraws of unsolvable layouts beyond the 40


# -- the distribution of 10k draws --------------------------------------------------
DRAWS = 10_000


def summaries(episodes, delta):
    """Per draw: cylinder centres (x, y), start and goal cells (y, z), shortest path."""
    centres, ends, steps = [], [], []
    for obstacles, start, goal, plus, _ in episodes:
        centres += [c.center[:2] for c in obstacles]
        s = tuple(round(v / delta) for v in start)
        g = tuple(round(v / delta) for v in goal)
        ends.append((*s[1:], *g[1:]))
        steps.append(lattice_graph.steps(plus, s, g))
    return np.array(centres), np.array(ends), np.array(steps)


def chi2_p(a: np.ndarray, b: np.ndarray) -> float:
    """Two-sample chi-square on the joint values of integer rows (bins with data)."""
    keys = np.unique(np.concatenate([a, b]), axis=0)
    count = lambda x: np.array([(x == k).all(axis=1).sum() for k in keys])  # noqa: E731
    table = np.stack([count(a), count(b)])
    table = table[:, table.sum(axis=0) >= 10]  # chi-square wants expected counts >= 5
    return float(stats.chi2_contingency(table)[1])


@functools.cache
def single_env_summaries():
    """:func:`summaries` of 10k seeded single-env resets on seeds the pool never uses."""
    env = UavGridEnv("D4")
    single = []
    for k in range(DRAWS):
        env.reset(seed=10**6 + k)
        task = env.task
        single.append((task.scene.obstacles, task.scene.start, task.scene.goal, task.plus, None))
    return summaries(single, env.config.delta)


def distribution_pvalues(monkeypatch=None, bias=None) -> dict[str, float]:
    env = UavGridEnv("D4")
    cfg, delta = env.config, env.config.delta
    if bias is not None:
        monkeypatch.setattr(layout_pool, "draw_obstacles", bias)
    n = 50
    pool = LayoutPool(cfg, env.task.world.lattice, n)
    streams = pool_episodes(pool, list(range(n)), DRAWS // n)  # autoresets: unseeded draws
    ours = summaries([ep for s in streams for ep in s], delta)
    theirs = single_env_summaries()
    assert (ours[2] >= 0).all() and (theirs[2] >= 0).all()  # every draw solvable
    cells = lambda c: np.floor(c / delta).astype(int)  # noqa: E731
    return {
        "centre x (KS)": float(stats.ks_2samp(ours[0][:, 0], theirs[0][:, 0]).pvalue),
        "centre y (KS)": float(stats.ks_2samp(ours[0][:, 1], theirs[0][:, 1]).pvalue),
        "centre cells (chi2)": chi2_p(cells(ours[0]), cells(theirs[0])),
        "endpoints (chi2)": chi2_p(ours[1][:, :2], theirs[1][:, :2]),
        "goal cells (chi2)": chi2_p(ours[1][:, 2:], theirs[1][:, 2:]),
        "shortest path (chi2)": chi2_p(ours[2][:, None], theirs[2][:, None]),
    }


def test_drawn_layouts_have_the_single_envs_distribution():
    """10k pool draws against 10k single-env draws: no test rejects at 1e-3 (fixed seeds,
    so the p-values are the same every run)."""
    pvalues = distribution_pvalues()
    assert min(pvalues.values()) > 1e-3, pvalues


def test_a_builder_one_cell_off_is_caught(monkeypatch):
    """The sibling: cylinder centres shifted by one lattice cell (+delta in x)."""

    def shifted(layout, cfg, rng):
        return [
            Cylinder((c.center[0] + cfg.delta, *c.center[1:]), c.radius, c.height)
            for c in draw_obstacles(layout, cfg, rng)
        ]

    pvalues = distribution_pvalues(monkeypatch, shifted)
    assert pvalues["centre x (KS)"] < 1e-6 and pvalues["centre cells (chi2)"] < 1e-6, pvalues
    assert pvalues["centre y (KS)"] > 1e-3  # the untouched coordinate still agrees


def test_layout_kinds_without_a_builder_are_refused():
    env = UavGridEnv("D4", layout=Layout.CLUTTER, obs_mode="sensor")
    with pytest.raises(ValueError, match="layout"):
        LayoutPool(env.config, env.task.world.lattice, 2)
