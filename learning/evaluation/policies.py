"""One loader for every learner's checkpoint: ``load_policy(path) -> (Policy, payload)``.

A checkpoint (:mod:`learning.experiments.checkpoint_file`) says what it is in its ``format``;
this module turns each format into an object of ``learning.evaluation.harness``'s ``Policy``
protocol (``reset(slot, env, obs, info)``, ``act(obs, slots)``), so the reliability
test (``mjpath evaluate``) and the video (``mjpath render``) take any of them:

==================================  =======================================  =================
format                              policy                                   memory
==================================  =======================================  =================
``mjpath-dqn-v2``                   :class:`learning.evaluation.harness.QPolicy`; with none; with
                                    ``episode_memory`` in its config,        ``episode_memory``
                                    :class:`~learning.dqn.episode_memory.        the moves tried at
                                    EpisodeMemoryPolicy`; with ``map_view``  each arm pose, per
                                    (the sensing DAgger), :class:`~learning. slot; with
                                    imitation.clutter.map_view.              ``map_view`` an
                                    MapViewPolicy`                           occupancy map of
                                                                             the rays, per slot
``mjpath-imitation-gridnav-v2``     :class:`~learning.imitation.gridnav.     kept by the env
                                    policy.GridNavPolicy` (blocked moves     (history, visits
                                    masked)                                  are observations)
``mjpath-imitation-uav-v2``         :class:`~learning.imitation.uav.policy.  history, visits,
                                    UavImitationPolicy` (blocked and         refused moves,
                                    refused moves masked)                    per slot
==================================  =======================================  =================

The imitation policies keep the masks their own held-out evaluators use by default,
so ``mjpath evaluate`` scores the policy the learner reports (tests check that both
give the same found and collision figures on the same trials).

The returned payload is the checkpoint's tree with ``env_id`` and ``env_kwargs``
always present (a GridNav checkpoint of an older run lacks them; they follow from
its feature layout) and ``spaces``: the observation size and action count the
policy needs, which :func:`check_fits` compares with an env's before any episode.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium as gym

from learning.dqn.episode_memory import EpisodeMemoryPolicy
from learning.dqn.networks import ObsNormaliser, QNetwork
from learning.env_ids import EnvIdError, check_env_id, check_env_kwargs
from learning.evaluation.harness import Policy, QPolicy
from learning.experiments import runs
from learning.experiments.checkpoint_file import CheckpointError, load_checkpoint
from learning.imitation.clutter.map_view import MapViewPolicy, MapViewSpec
from learning.imitation.gridnav import policy as gridnav
from learning.imitation.uav import policy as uav

#: the acting rules of a DQN checkpoint (:func:`load_policy`)
ACTINGS = ("greedy", "memory")
#: every format :func:`load_policy` reads
FORMATS = (runs.CHECKPOINT_FORMAT, gridnav.CHECKPOINT_FORMAT, uav.CHECKPOINT_FORMAT)


def load_policy(
    path: str | os.PathLike[str], acting: str | None = None
) -> tuple[Policy, dict[str, Any]]:
    """The greedy policy of any mjpath checkpoint, and its payload (see the module docstring).

    ``acting`` (DQN checkpoints): ``"greedy"`` or ``"memory"``
    (:class:`learning.dqn.episode_memory.EpisodeMemoryPolicy`); None: as the checkpoint's
    config says (``episode_memory``).

    Raises:
        ValueError: an unknown ``acting``.

    Raises:
        CheckpointError: missing, unreadable, foreign or inconsistent file.
    """
    if acting is not None and acting not in ACTINGS:
        raise ValueError(f"acting: expected one of {', '.join(ACTINGS)}, got {acting!r}")
    tree = load_checkpoint(path)
    kind = tree.get("format")
    if kind == gridnav.CHECKPOINT_FORMAT:
        tree.setdefault("env_id", gridnav.ENV_ID)
    elif kind == uav.CHECKPOINT_FORMAT:
        tree.setdefault("env_id", uav.ENV_ID)
        tree.setdefault("env_kwargs", dict(uav.D4_KWARGS))
    elif kind != runs.CHECKPOINT_FORMAT:
        known = ", ".join(FORMATS)
        raise CheckpointError(
            f"{path}: format {repr(kind)[:60]} is not a policy checkpoint (one of: {known})"
        )
    _check_env(tree, path)  # before any network is built or any env made
    try:
        if kind == runs.CHECKPOINT_FORMAT:
            policy, payload = QPolicy.from_checkpoint(str(path))
            if payload.get("algo") == "pqn":  # the DQN's format, PQN's network: say which
                policy.name = "pqn"
            if _acting(payload, acting) == "memory":
                policy = EpisodeMemoryPolicy(policy.q, policy.normalise, f"{policy.name}+memory")
            net = payload["network"]
            obs_dim = net["obs_dim"]
            view = _map_view(payload)
            if view is not None:  # the network also reads its own map of the rays
                policy = MapViewPolicy(policy, view, name=_algo(payload).removesuffix("-clutter"))
                obs_dim -= view.size
            payload["spaces"] = {"obs_dim": obs_dim, "n_actions": net["n_actions"]}
            return policy, payload
        if kind == gridnav.CHECKPOINT_FORMAT:
            net = gridnav.PolicyMLP.from_checkpoint(tree)
            tree.setdefault("env_kwargs", gridnav.spec_kwargs(net.spec))
            tree["spaces"] = {"obs_dim": net.spec.size, "n_actions": 4}
            return gridnav.GridNavPolicy(net, name=_algo(tree)), tree
        net = uav.UavPolicyNet.from_checkpoint(tree)
        tree["spaces"] = {"obs_dim": uav.OBS_DIM, "n_actions": uav.N_ACTIONS}
        return uav.UavImitationPolicy(net, name=_algo(tree)), tree
    except (KeyError, TypeError, RuntimeError, ValueError, AttributeError, OverflowError) as exc:
        if isinstance(exc, CheckpointError):
            raise
        raise CheckpointError(f"checkpoint {path} is inconsistent: {exc}") from None


def trained_policy(
    q: QNetwork, normaliser: ObsNormaliser, episode_memory: bool, name: str = "dqn"
) -> QPolicy:
    """The policy a training run's own evaluation scores: as its checkpoint acts by default
    (the episode memory, named ``name+memory``, when the config asks for it, else greedy)."""
    if episode_memory:
        return EpisodeMemoryPolicy(q, normaliser, f"{name}+memory")
    return QPolicy(q, normaliser, name)


def _check_env(tree: dict[str, Any], path: str | os.PathLike[str]) -> None:
    """CheckpointError unless the header's env fields are data a policy may use.

    ``env_id`` (and ``config.env_id`` where the header has a config) must be registered
    ids naming no module (:func:`learning.env_ids.check_env_id`); ``env_kwargs`` an
    object with string keys.
    """
    config = tree.get("config")
    fields = [("env_id", tree.get("env_id"))]
    if isinstance(config, dict) and "env_id" in config:
        fields.append(("config.env_id", config["env_id"]))
    try:
        for name, value in fields:
            check_env_id(value, f"{path}: {name}")
        check_env_kwargs(tree.get("env_kwargs", {}), f"{path}: env_kwargs")
    except EnvIdError as exc:
        raise CheckpointError(str(exc)) from None


def _map_view(payload: dict[str, Any]) -> MapViewSpec | None:
    """The :class:`MapViewSpec` of a sensing learner's checkpoint (config ``map_view``)."""
    config = payload.get("config")
    raw = config.get("map_view") if isinstance(config, dict) else None
    return None if raw is None else MapViewSpec.from_dict(raw)


def _acting(payload: dict[str, Any], acting: str | None) -> str:
    if acting is not None:
        return acting
    config = payload.get("config")
    memory = isinstance(config, dict) and config.get("episode_memory") is True
    return "memory" if memory else "greedy"


def _algo(tree: dict[str, Any]) -> str:
    """The learner's name (bc, dagger) from the checkpoint's config, for reports."""
    config = tree.get("config")
    algo = config.get("algo") if isinstance(config, dict) else None
    return algo if isinstance(algo, str) else "imitation"


def check_fits(payload: dict[str, Any], env: gym.Env, env_id: str) -> None:
    """CheckpointError when the policy's observation size or action count is not ``env``'s."""
    want = payload["spaces"]
    space = env.observation_space
    obs_dim = int(space.shape[0]) if space.shape and len(space.shape) == 1 else None
    n_actions = (
        int(env.action_space.n) if isinstance(env.action_space, gym.spaces.Discrete) else None
    )
    if (want["obs_dim"], want["n_actions"]) != (obs_dim, n_actions):
        raise CheckpointError(
            f"checkpoint was trained on {payload['env_id']} with obs_dim={want['obs_dim']}, "
            f"n_actions={want['n_actions']}; {env_id} has obs_dim={obs_dim}, n_actions={n_actions}"
        )
