"""Write an A* expert dataset of random GridNav maps (the external file's .npz layout).

    mjpath dataset --maps 2000 --root 0 --out data/gridnav_3x3.npz
    mjpath dataset --maps 100 --view 5 --no-goal-delta --history 3 --out small.npz

Keys: X_train (float32), y_train (int8), env_indices, path_lengths, obstacle_counts,
obstacle_densities (as in tests/data/robot_navigation), plus map_ids, map_seeds,
optimal_moves (N, 4 bool), starts, goals, occupancy, obs_spec. Map i is drawn from
``np.random.default_rng(root * 10**6 + i)``. Exit 1 with one line on a user error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from learning.imitation.gridnav.data import expert_dataset
from mjpath.parser import ArgumentParser
from sim.gridnav.maps import MapConfig, ObsSpec, map_seeds, maps_from_seeds


def add_spec_args(parser: argparse.ArgumentParser) -> None:
    """The ObsSpec flags shared with mjpath train --env mjpath/GridNav-v0."""
    parser.add_argument("--view", type=int, default=3, help="local view side (odd)")
    parser.add_argument("--no-goal-delta", action="store_true", help="omit the goal delta")
    parser.add_argument("--history", type=int, default=0, help="last k actions one-hot")
    parser.add_argument("--visits", action="store_true", help="visit-count channel of the view")
    parser.add_argument("--memory", type=int, default=0, help="seen-map crop side (odd, 0 = off)")


def spec_from_args(args: argparse.Namespace) -> ObsSpec:
    return ObsSpec(args.view, not args.no_goal_delta, args.history, args.visits, args.memory)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", type=int, required=True, help="number of random maps")
    parser.add_argument("--root", type=int, default=0, help="map seed root")
    parser.add_argument("--density", type=float, nargs=2, default=(0.1, 0.4))
    add_spec_args(parser)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    try:
        cfg = MapConfig(density=tuple(args.density))
        ds = expert_dataset(
            maps_from_seeds(map_seeds(args.root, args.maps), cfg), spec_from_args(args)
        )
        args.out.parent.mkdir(parents=True, exist_ok=True)
        ds.save(args.out)
    except (ValueError, OSError) as exc:
        print(f"mjpath dataset: error: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {args.out}: {len(ds)} samples x {ds.X.shape[1]} features from {args.maps} maps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
