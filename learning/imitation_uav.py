"""Imitation of the exact lattice expert on the 3-D UAV task (issue 7, item 5).

The GridNav pipeline (:mod:`learning.imitation`) carried to the UAV lattice of
``mjpath/UavSensor-v0``. With ``layout="d4", delta=0.5`` its scenes are, seed for
seed, those of ``mjpath/UavGrid-D4-v0`` (same ``random_scene`` call on the same
generator); only the observation differs.

* **Features** (:class:`UavFeatures`), in this order:

  =============  ========  ======================================================
  block          length    meaning
  =============  ========  ======================================================
  goal vector    3         env obs 0-2, ``(g - a) / lambda``
  patch          27        env obs 3-29: the robot sphere collides at waypoint
                           ``a + delta (i, j, k)`` (MuJoCo, ``World.occupancy``),
                           C order, outside the workspace = 1
  rays           14        env obs 30-43 (optional): rangefinders / range
  history        ``6 k``   last ``k`` attempted actions one-hot, oldest first,
                           zero blocks before the k-th step (optional)
  visits         27        arrivals at each patch waypoint so far (current one
                           included), ``min(n, 3) / 3``; outside = 0 (optional)
  refused        6         1 for each thesis move already refused from this
                           waypoint in this episode (a bump memory; optional)
  =============  ========  ======================================================

* **Expert** (:class:`LatticeExpert`): the breadth-first distance field of
  :func:`sim.planning.lattice_distance_field` on the episode's own edge table
  (``task.plus``: swept segments checked by MuJoCo, the step rule's edges); the
  label is :func:`sim.planning.thesis_action_towards` (first optimal action in
  action order) and every action that goes one move closer is *optimal*.
* **Data** (:func:`collect`): episodes on env seeds, ``beta`` = probability that
  the expert's action is executed (1 = expert demonstrations, BC; below 1 = DAgger
  rollouts); every visited state is labelled by the expert from where it is.
* **Learner** (:class:`UavPolicyNet`, trained by :func:`learning.imitation.fit_policy`),
  **policy** (:class:`UavImitationPolicy`, the ``learning.evaluate.Policy``
  protocol: ``reset(slot, env, obs, info)`` / ``act(obs, slots)``, with the
  history and visit memory per slot), and :func:`to_dqn_checkpoint`: a memoryless
  policy exported as an ``mjpath-dqn-v1`` checkpoint (logits as Q-values), which
  ``scripts/evaluate.py --checkpoint`` and ``scripts/render.py --checkpoint`` load.
* **Seeds**: :func:`training_seeds` never returns a seed of the evaluation trials
  (``learning.evaluate.trial_seeds(eval_seed, r, eval_trials)`` for r < 3).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from learning.dqn import make_env
from learning.evaluate import trial_seeds
from learning.imitation import BCConfig, fit_policy
from learning.networks import ObsNormaliser, QNetwork
from sim.lattice import THESIS_MOVES
from sim.planning import lattice_distance_field, thesis_action_towards

ENV_ID = "mjpath/UavSensor-v0"
#: The thesis' D4 (T2: delta 0.5) seen through the sensor observation.
D4_KWARGS: dict[str, Any] = {"layout": "d4", "delta": 0.5}
N_ACTIONS = 6
GOAL, PATCH, RAYS = slice(0, 3), slice(3, 30), slice(30, 44)
#: patch index (C order, centre 13) of each thesis move's target waypoint
MOVE_CELL = 13 + THESIS_MOVES @ np.array([9, 3, 1])
VISIT_CAP = 3
_AXIS_COLUMN = {2: 0, 1: 1, 0: 2}  # lattice axis -> column of the +z, +y, +x edge table


@dataclass(frozen=True)
class UavFeatures:
    """Feature layout (see the module docstring's table).

    Attributes:
        rays: include the 14 rangefinder readings.
        history: last k actions one-hot.
        visits: visit-count channel over the patch.
        refused: the moves already refused from the current waypoint (6 flags).
            The patch shows waypoints, not segments: a move between two free
            waypoints whose segment clips an obstacle is refused, and only this
            memory tells the net so.
    """

    rays: bool = False
    history: int = 0
    visits: bool = False
    refused: bool = False

    @property
    def env_columns(self) -> np.ndarray:
        """Indices of the env observation used, in order."""
        return np.arange(44 if self.rays else 30)

    @property
    def size(self) -> int:
        n = len(self.env_columns) + N_ACTIONS * self.history
        return n + 27 * self.visits + N_ACTIONS * self.refused

    @property
    def memoryless(self) -> bool:
        return self.history == 0 and not self.visits and not self.refused


# ----------------------------------------------------------------------------- expert


def optimal_actions(plus: np.ndarray, dist: np.ndarray, here: tuple[int, int, int]) -> np.ndarray:
    """``(6,)`` bool: legal thesis actions from ``here`` that go one move closer."""
    out = np.zeros(N_ACTIONS, bool)
    if dist[here] <= 0:
        return out
    for action, move in enumerate(THESIS_MOVES):
        target = tuple(int(v) for v in np.add(here, move))
        if not all(0 <= t < n for t, n in zip(target, dist.shape, strict=True)):
            continue
        axis = int(np.flatnonzero(move)[0])
        low = here if move[axis] > 0 else target
        out[action] = bool(plus[(*low, _AXIS_COLUMN[axis])]) and dist[target] == dist[here] - 1
    return out


class LatticeExpert:
    """The exact lattice expert of one episode (``task``: a ``UavGridTask`` after reset)."""

    def __init__(self, task: Any) -> None:
        self.task = task
        self.dist = lattice_distance_field(task.plus, tuple(task.goal_index))

    def label(self) -> int:
        """The expert's action from the task's current waypoint (not at the goal)."""
        action = thesis_action_towards(self.task.plus, self.dist, tuple(self.task.index))
        if action is None:
            raise RuntimeError("the lattice expert has no move (at the goal or unreachable)")
        return action

    def optimal(self) -> np.ndarray:
        return optimal_actions(self.task.plus, self.dist, tuple(self.task.index))


# ----------------------------------------------------------------------------- policy


class UavPolicyNet(nn.Module):
    """``features (B, F) -> logits (B, 6)``: ReLU MLP with dropout, input normalised inside.

    The env columns are mapped by the observation space's bounds onto [-1, 1]
    (``ObsNormaliser.from_space``, as the DQN does); history and visits pass as is.
    """

    def __init__(
        self,
        features: UavFeatures,
        offset: np.ndarray,
        scale: np.ndarray,
        hidden: tuple[int, ...] = (256, 256),
        dropout: float = 0.1,
    ) -> None:
        super().__init__()
        self.features, self.hidden, self.dropout = features, tuple(hidden), dropout
        self.register_buffer("offset", torch.as_tensor(np.asarray(offset, np.float32)))
        self.register_buffer("scale", torch.as_tensor(np.asarray(scale, np.float32)))
        layers: list[nn.Module] = []
        width = features.size
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ReLU(), nn.Dropout(dropout)]
            width = h
        layers.append(nn.Linear(width, N_ACTIONS))
        self.net = nn.Sequential(*layers)

    @classmethod
    def for_env(
        cls, env: gym.Env, features: UavFeatures, hidden: tuple[int, ...], dropout: float
    ) -> UavPolicyNet:
        norm = ObsNormaliser.from_space(env.observation_space)
        cols = features.env_columns
        extra = features.size - len(cols)
        offset = np.concatenate([norm.offset[cols], np.zeros(extra, np.float32)])
        scale = np.concatenate([norm.scale[cols], np.ones(extra, np.float32)])
        return cls(features, offset, scale, hidden, dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net((x - self.offset) / self.scale)

    def checkpoint(self, extra: dict | None = None) -> dict:
        return {
            "format": "mjpath-imitation-uav-v1",
            "state_dict": self.state_dict(),
            "features": dataclasses.asdict(self.features),
            "hidden": list(self.hidden),
            "dropout": self.dropout,
            **(extra or {}),
        }

    @classmethod
    def from_checkpoint(cls, ckpt: dict) -> UavPolicyNet:
        if ckpt.get("format") != "mjpath-imitation-uav-v1":
            raise ValueError("not a UAV imitation checkpoint (format mjpath-imitation-uav-v1)")
        features = UavFeatures(**ckpt["features"])
        sd = ckpt["state_dict"]
        net = cls(
            features, sd["offset"].numpy(), sd["scale"].numpy(), ckpt["hidden"], ckpt["dropout"]
        )
        net.load_state_dict(sd)
        return net.eval()


def to_dqn_checkpoint(
    net: UavPolicyNet, path: str, env_id: str, env_kwargs: dict, config: dict
) -> None:
    """Write a memoryless policy as an ``mjpath-dqn-v1`` checkpoint (logits = "Q-values").

    The greedy action of the exported Q-network equals the policy's unmasked
    argmax on every observation: same affine input map, same layers (dropout is
    the identity at evaluation), ray columns given zero weight when unused.
    """
    from learning import runs

    if not net.features.memoryless:
        raise ValueError("only a memoryless policy fits the DQN checkpoint (no history/visits)")
    linears = [m for m in net.net if isinstance(m, nn.Linear)]
    q = QNetwork(44, N_ACTIONS, net.hidden)
    q_linears = [m for m in q.modules() if isinstance(m, nn.Linear)]
    cols = net.features.env_columns
    offset, scale = np.zeros(44, np.float32), np.ones(44, np.float32)
    offset[cols], scale[cols] = net.offset.numpy(), net.scale.numpy()
    with torch.no_grad():
        for k, (src, dst) in enumerate(zip(linears, q_linears, strict=True)):
            if k == 0:
                dst.weight.zero_()
                dst.weight[:, torch.as_tensor(cols)] = src.weight
            else:
                dst.weight.copy_(src.weight)
            dst.bias.copy_(src.bias)
    runs.save_policy_checkpoint(
        path, q, ObsNormaliser(offset, scale), hidden=net.hidden, config=config,
        env_id=env_id, env_kwargs=env_kwargs, extra={"algo": "imitation"},
    )  # fmt: skip


@dataclass
class _Memory:
    """One episode's memory: attempted actions, arrivals per waypoint (padded by
    one), the waypoint each action was taken from, and the refused (waypoint, action)s."""

    history: list[int]
    visits: np.ndarray
    here: tuple[int, int, int]
    before: tuple[int, int, int] | None = None
    refused: set = field(default_factory=set)


class UavImitationPolicy:
    """A trained :class:`UavPolicyNet` as a ``learning.evaluate.Policy`` (greedy).

    Works on ``mjpath/UavSensor-v0`` (any layout; the patch comes from its
    observation) in ``learning.evaluate.evaluate`` / ``run_trials``. It reads the
    waypoint index from ``env.unwrapped.task`` for the visit channel only.
    ``mask_blocked``: never pick a move whose target waypoint the patch shows as
    occupied or outside (local information). A segment that clips an obstacle
    between two free waypoints is not visible in the patch; ``mask_refused`` never
    repeats a move that was refused from the same waypoint (the robot knows its move
    failed: it did not arrive), without it a deterministic policy retries forever.
    """

    def __init__(
        self,
        net: UavPolicyNet,
        mask_blocked: bool = True,
        mask_refused: bool = True,
        name: str = "imitation",
    ) -> None:
        self.net, self.name = net.eval(), name
        self.mask_blocked, self.mask_refused = mask_blocked, mask_refused
        self.features = net.features
        self.envs: dict[int, gym.Env] = {}
        self.memory: dict[int, _Memory] = {}

    def reset(self, slot: int, env: gym.Env, obs: np.ndarray, info: dict[str, Any]) -> None:
        task = env.unwrapped.task
        self.envs[slot] = env
        visits = np.zeros(tuple(s + 2 for s in task.shape), np.int32)  # padded by one
        here = tuple(task.index)
        visits[tuple(i + 1 for i in here)] = 1
        self.memory[slot] = _Memory([], visits, here)

    def observe(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        """Features ``(k, F)`` of the current states (records arrivals and refusals)."""
        f = self.features
        for s in slots:
            mem, here = self.memory[s], tuple(self.envs[s].unwrapped.task.index)
            if here != mem.here:
                mem.visits[tuple(i + 1 for i in here)] += 1
                mem.here = here
            elif mem.before == here:
                mem.refused.add((here, mem.history[-1]))
        blocks = [np.asarray(obs, np.float32)[:, f.env_columns]]
        if f.history:
            h = np.zeros((len(slots), f.history, N_ACTIONS), np.float32)
            for n, s in enumerate(slots):
                past = self.memory[s].history[-f.history :]
                for j, a in enumerate(past):
                    h[n, f.history - len(past) + j, a] = 1.0
            blocks.append(h.reshape(len(slots), -1))
        if f.visits:
            v = np.zeros((len(slots), 27), np.float32)
            for n, s in enumerate(slots):
                mem = self.memory[s]
                i, j, k = mem.here  # padded index of neighbour -1
                patch = mem.visits[i : i + 3, j : j + 3, k : k + 3].reshape(-1)
                v[n] = np.minimum(patch, VISIT_CAP) / VISIT_CAP
            blocks.append(v)
        if f.refused:
            r = np.zeros((len(slots), N_ACTIONS), np.float32)
            for n, s in enumerate(slots):
                mem = self.memory[s]
                r[n] = [(mem.here, a) in mem.refused for a in range(N_ACTIONS)]
            blocks.append(r)
        return np.concatenate(blocks, axis=1)

    def greedy(self, X: np.ndarray, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        """Argmax of the logits over the moves the masks allow (call after observe)."""
        with torch.no_grad():
            logits = self.net(torch.from_numpy(np.ascontiguousarray(X)))
        blocked = np.zeros((len(slots), N_ACTIONS), bool)
        if self.mask_blocked:
            blocked |= np.asarray(obs)[:, 3 + MOVE_CELL] > 0.5
        if self.mask_refused:
            for n, s in enumerate(slots):
                mem = self.memory[s]
                for a in range(N_ACTIONS):
                    blocked[n, a] |= (mem.here, a) in mem.refused
        blocked[blocked.all(axis=1)] = False  # boxed in: let the net choose
        logits = logits.masked_fill(torch.from_numpy(blocked), -torch.inf)
        return logits.argmax(dim=1).numpy()

    def commit(self, slots: np.ndarray, actions: np.ndarray) -> None:
        """Record the actions actually executed (they enter the history)."""
        for s, a in zip(slots, actions, strict=True):
            mem = self.memory[s]
            mem.history.append(int(a))
            mem.before = mem.here

    def act(self, obs: np.ndarray, slots: np.ndarray) -> np.ndarray:
        X = self.observe(obs, slots)
        actions = self.greedy(X, obs, slots)
        self.commit(slots, actions)
        return actions


# ----------------------------------------------------------------------------- data


def training_seeds(n: int, stream: int, eval_seed: int = 0, eval_trials: int = 1000) -> np.ndarray:
    """``n`` env seeds of stream ``stream``, none of them an evaluation trial's seed."""
    held_out = np.concatenate([trial_seeds(eval_seed, r, eval_trials) for r in range(3)])
    rng = np.random.default_rng([7919, stream])
    seeds = rng.integers(0, 2**31 - 1, size=n + len(held_out) + 16)
    seeds = seeds[~np.isin(seeds, held_out)]
    _, first = np.unique(seeds, return_index=True)
    return seeds[np.sort(first)][:n]


@dataclass
class UavDataset:
    """Expert-labelled samples: ``X (N, F)`` float32, ``y (N,)`` int8, ``optimal (N, 6)``
    bool, ``episode (N,)`` int64 index into ``seeds``."""

    X: np.ndarray
    y: np.ndarray
    optimal: np.ndarray
    episode: np.ndarray
    seeds: np.ndarray
    features: UavFeatures

    def __len__(self) -> int:
        return len(self.y)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.X, self.y, self.optimal

    def concat(self, other: UavDataset) -> UavDataset:
        """Both sets, duplicate (scene, features) rows dropped (loops repeat states)."""
        X = np.concatenate([self.X, other.X])
        episode = np.concatenate([self.episode, other.episode + len(self.seeds)])
        key = np.ascontiguousarray(np.concatenate([episode[:, None].astype(np.float32), X], 1))
        _, first = np.unique(key.view(np.void(key.shape[1] * 4)), return_index=True)
        keep = np.sort(first)
        return UavDataset(
            X[keep],
            np.concatenate([self.y, other.y])[keep],
            np.concatenate([self.optimal, other.optimal])[keep],
            episode[keep],
            np.concatenate([self.seeds, other.seeds]),
            self.features,
        )


@dataclass
class EpisodeStats:
    """Per-episode outcomes ``(M,)``: success, steps, accepted moves, refused moves
    (obstacle collisions + out of bounds), obstacle collisions, lattice-optimal moves,
    fraction of the executed actions that were optimal from where they were taken."""

    success: np.ndarray
    steps: np.ndarray
    moves: np.ndarray
    refused: np.ndarray
    collisions: np.ndarray
    optimal_steps: np.ndarray
    on_policy_optimal: np.ndarray
    seconds: float = 0.0
    decision_s: list[float] = field(default_factory=list)

    def summary(self) -> dict[str, float | None]:
        ok = self.success
        eff = self.optimal_steps[ok] / np.maximum(self.moves[ok], 1)
        spl = np.where(ok, self.optimal_steps / np.maximum(self.moves, self.optimal_steps), 0)
        return {
            "episodes": len(ok),
            "success_rate": float(ok.mean()),
            "path_efficiency": float(eff.mean()) if ok.any() else None,
            "spl": float(spl.mean()),
            "refused_per_episode": float(self.refused.mean()),
            "collisions_per_episode": float(self.collisions.mean()),
            "collision_episode_rate": float((self.collisions > 0).mean()),
            "on_policy_optimal_acc": float(
                np.sum(self.on_policy_optimal * self.steps) / max(self.steps.sum(), 1)
            ),
            "mean_steps": float(self.steps.mean()),
            # learning.evaluate's keys, for one table with the DQN and A*
            "found_path_rate": float(ok.mean()),
            "collision_rate": float((self.collisions > 0).mean()),
            "mean_path_ratio": float(np.mean(1.0 / eff)) if ok.any() else None,
        }


def collect(
    seeds: np.ndarray,
    policy: UavImitationPolicy | None,
    features: UavFeatures,
    *,
    beta: float,
    rng: np.random.Generator,
    env_kwargs: dict | None = None,
    env_id: str = ENV_ID,
    batch: int = 32,
    label: bool = True,
    random_ties: bool = True,
) -> tuple[UavDataset | None, EpisodeStats]:
    """One episode per seed, ``batch`` envs side by side; the executed action is the
    expert's with probability ``beta`` (per step), else the learner's.

    The label ``y`` is the expert's first optimal action in action order
    (``thesis_action_towards``); with ``random_ties`` the expert *executes* a random
    optimal action. Why: the first-in-order expert does all its z moves, then y,
    then x, so its own past moves predict its next one ("after forward, never up"),
    a shortcut that a learner with action history copies and that fails as soon
    as its own past differs (measured: 14 % success with history on D4).

    ``policy`` None means pure expert (``beta`` must be 1). With ``label`` every
    visited state is returned with the expert's label and optimal set.
    """
    if policy is None and beta < 1:
        raise ValueError("collect without a learner needs beta = 1")
    kwargs = dict(D4_KWARGS if env_kwargs is None else env_kwargs)
    envs = [make_env(env_id, kwargs) for _ in range(min(batch, len(seeds)))]
    holder = policy or UavImitationPolicy(_NullNet(features), mask_blocked=False)
    n = len(seeds)
    succ, steps, moves = np.zeros(n, bool), np.zeros(n, np.int64), np.zeros(n, np.int64)
    refused, colls = np.zeros(n, np.int64), np.zeros(n, np.int64)
    opt_steps, good = np.zeros(n, np.int64), np.zeros(n, np.int64)
    xs, ys, opts, eps = [], [], [], []
    obs = np.zeros((len(envs), 44), np.float32)
    current = np.full(len(envs), -1)
    experts: list[LatticeExpert | None] = [None] * len(envs)
    nxt = 0
    t0 = time.perf_counter()

    def start(slot: int) -> None:
        nonlocal nxt
        if nxt >= n:
            current[slot] = -1
            return
        o, info = envs[slot].reset(seed=int(seeds[nxt]))
        obs[slot], current[slot] = o, nxt
        nxt += 1
        holder.reset(slot, envs[slot], o, info)
        experts[slot] = LatticeExpert(envs[slot].unwrapped.task)

    for slot in range(len(envs)):
        start(slot)
    while (current >= 0).any():
        slots = np.flatnonzero(current >= 0)
        X = holder.observe(obs[slots], slots)
        label_a = np.array([experts[s].label() for s in slots])
        optimal = np.stack([experts[s].optimal() for s in slots])
        expert_a = label_a
        if random_ties:  # the expert's executed move: any optimal one, at random
            pick = rng.random(optimal.shape) * optimal
            expert_a = np.where(optimal.any(axis=1), pick.argmax(axis=1), expert_a)
        if policy is None:
            actions = expert_a
        else:
            learner = policy.greedy(X, obs[slots], slots)
            actions = np.where(rng.random(len(slots)) < beta, expert_a, learner)
        holder.commit(slots, actions)
        if label:
            xs.append(X)
            ys.append(label_a)
            opts.append(optimal)
            eps.append(current[slots].copy())
        for s, a, ok in zip(slots, actions, optimal[np.arange(len(slots)), actions], strict=True):
            o, _, term, trunc, info = envs[s].step(int(a))
            i = current[s]
            steps[i] += 1
            good[i] += ok
            refused[i] += info["collision"] or info["out_of_bounds"]
            obs[s] = o
            if term or trunc:
                task = envs[s].unwrapped.task
                succ[i], moves[i], colls[i] = term, task.moves, task.collisions
                opt_steps[i] = info["optimal_steps"]
                start(s)
    for env in envs:
        env.close()
    stats = EpisodeStats(
        succ, steps, moves, refused, colls, opt_steps, good / np.maximum(steps, 1),
        time.perf_counter() - t0,
    )  # fmt: skip
    if not label:
        return None, stats
    data = UavDataset(
        np.concatenate(xs),
        np.concatenate(ys).astype(np.int8),
        np.concatenate(opts),
        np.concatenate(eps).astype(np.int64),
        np.asarray(seeds),
        features,
    )
    return data, stats


class _NullNet(nn.Module):
    """Stands in for a net when only the expert acts (features, no decisions)."""

    def __init__(self, features: UavFeatures) -> None:
        super().__init__()
        self.features = features


# ----------------------------------------------------------------------------- runs


@dataclass(frozen=True)
class UavImitateConfig:
    """One UAV imitation experiment.

    Attributes:
        algo: ``"bc"`` or ``"dagger"``.
        env_kwargs: ``mjpath/UavSensor-v0`` arguments (default: D4, delta 0.5).
        train_scenes: expert demonstration episodes (seed stream 0).
        val_scenes: validation demonstrations (stream 1).
        features: input layout.
        bc: network and fit settings (``BCConfig.hidden``, ``loss`` ...).
        iterations: DAgger rounds; each rolls out on ``fresh_scenes`` new scenes
            (stream 2 + round), mixing ``beta * beta_decay**round``.
        beta, beta_decay, fresh_scenes: see ``iterations``.
        seed: DAgger mixing draws.
        eval_seed: the evaluation trials' seed (their seeds are never trained on).
    """

    algo: str = "dagger"
    env_kwargs: dict = field(default_factory=lambda: dict(D4_KWARGS))
    train_scenes: int = 2000
    val_scenes: int = 200
    features: UavFeatures = field(default_factory=UavFeatures)
    bc: BCConfig = field(
        default_factory=lambda: BCConfig(
            hidden=(256, 256),
            dropout=0.1,
            lr=2e-3,
            batch_size=256,
            max_epochs=40,
            patience=5,
            loss="optimal",
        )
    )
    iterations: int = 4
    beta: float = 0.5
    beta_decay: float = 0.5
    fresh_scenes: int = 1000
    seed: int = 0
    eval_seed: int = 0

    def __post_init__(self) -> None:
        if self.algo not in ("bc", "dagger"):
            raise ValueError(f"algo must be 'bc' or 'dagger', got {self.algo!r}")
        if self.train_scenes < 1 or self.val_scenes < 1:
            raise ValueError("train_scenes and val_scenes must be >= 1")


@dataclass
class UavImitateResult:
    net: UavPolicyNet
    data: UavDataset
    rounds: list[dict]
    seconds: float


def imitate_uav(cfg: UavImitateConfig) -> UavImitateResult:
    """Expert demonstrations, BC, then (``dagger``) rounds of rollout-label-aggregate-refit."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(cfg.seed)
    seeds = lambda stream, k: training_seeds(k, stream, cfg.eval_seed)  # noqa: E731
    kw = cfg.env_kwargs
    train, _ = collect(
        seeds(0, cfg.train_scenes), None, cfg.features, beta=1.0, rng=rng, env_kwargs=kw
    )
    val, _ = collect(seeds(1, cfg.val_scenes), None, cfg.features, beta=1.0, rng=rng, env_kwargs=kw)
    probe = make_env(ENV_ID, kw)
    torch.manual_seed(cfg.bc.seed)
    net = UavPolicyNet.for_env(probe, cfg.features, cfg.bc.hidden, cfg.bc.dropout)
    probe.close()
    res = fit_policy(net, train.arrays(), val.arrays(), cfg.bc, seeded=True)
    rounds = [_round_stats(-1, 1.0, len(train), len(train), None, res)]
    data = train
    for i in range(cfg.iterations if cfg.algo == "dagger" else 0):
        beta = cfg.beta * cfg.beta_decay**i
        policy = UavImitationPolicy(res.net, mask_blocked=True)
        new, stats = collect(
            seeds(2 + i, cfg.fresh_scenes), policy, cfg.features, beta=beta, rng=rng, env_kwargs=kw
        )
        data = data.concat(new)
        res = fit_policy(res.net, data.arrays(), val.arrays(), cfg.bc)
        rounds.append(_round_stats(i, beta, len(new), len(data), stats, res))
    return UavImitateResult(res.net, data, rounds, time.perf_counter() - t0)


def _round_stats(i: int, beta: float, new: int, total: int, stats, res) -> dict:
    return {
        "round": i,
        "beta": beta,
        "new_samples": new,
        "total_samples": total,
        "rollout_success": None if stats is None else float(stats.success.mean()),
        "val_optimal_acc": res.val_optimal_acc[res.best_epoch],
        "epochs": len(res.val_loss),
        "seconds": res.seconds,
    }


def evaluate_uav(
    net: UavPolicyNet | None,
    *,
    trials: int = 1000,
    eval_seed: int = 0,
    env_kwargs: dict | None = None,
    mask_blocked: bool = True,
    mask_refused: bool = True,
) -> dict:
    """Greedy episodes on the trials ``trial_seeds(eval_seed, 0, trials)`` (the first
    repeat of ``scripts/evaluate.py --seed eval_seed``); ``net`` None = the expert.

    Also: optimal-move accuracy of the net on the expert's own states of those
    scenes, and the time of one decision (batch 1) vs one lattice BFS.
    """
    kw = dict(D4_KWARGS if env_kwargs is None else env_kwargs)
    seeds = trial_seeds(eval_seed, 0, trials)
    rng = np.random.default_rng(0)
    feats = net.features if net is not None else UavFeatures()
    policy = None if net is None else UavImitationPolicy(net, mask_blocked, mask_refused)
    _, stats = collect(
        seeds, policy, feats, beta=0.0 if policy else 1.0, rng=rng, env_kwargs=kw, label=False
    )
    out: dict = {
        "env": ENV_ID,
        "env_kwargs": kw,
        "trials": trials,
        "eval_seed": eval_seed,
        "mask_blocked": mask_blocked,
        "mask_refused": mask_refused,
        "rollout": stats.summary(),
        "seconds": stats.seconds,
    }
    demo, _ = collect(seeds, None, feats, beta=1.0, rng=rng, env_kwargs=kw)
    if net is not None:
        with torch.no_grad():
            pred = net(torch.from_numpy(demo.X)).argmax(dim=1).numpy()
        out["heldout_expert_states"] = {
            "samples": len(demo),
            "step_acc": float(np.mean(pred == demo.y)),
            "optimal_acc": float(demo.optimal[np.arange(len(pred)), pred].mean()),
        }
    out["timing"] = _timing(net, demo, kw)
    return out


def _timing(net: UavPolicyNet | None, demo: UavDataset, kw: dict) -> dict:
    env = make_env(ENV_ID, kw)
    env.reset(seed=0)
    task = env.unwrapped.task
    t = []
    for _ in range(50):
        t0 = time.perf_counter()
        lattice_distance_field(task.plus, tuple(task.goal_index))
        t.append(time.perf_counter() - t0)
    out = {"lattice_bfs_s": float(np.median(t)), "torch_threads": torch.get_num_threads()}
    t = []
    for k in range(20):
        t0 = time.perf_counter()
        env.reset(seed=k + 1)
        t.append(time.perf_counter() - t0)
    out["env_reset_s"] = float(np.median(t))  # layout + MuJoCo occupancy and edge table
    env.close()
    if net is not None:
        one = torch.from_numpy(demo.X[:1])
        t = []
        with torch.no_grad():
            for _ in range(200):
                t0 = time.perf_counter()
                net(one).argmax(dim=1)
                t.append(time.perf_counter() - t0)
        out["policy_decision_s"] = float(np.median(t))
    return out
