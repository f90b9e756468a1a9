"""Hyperparameter search on Ray Tune: ASHA on a periodic greedy evaluation, exact trial resume.

A search trains one preset (``best-d4``, ...) with the fields of a *space file*
drawn per trial::

    {"learning_rate": {"loguniform": [1e-4, 3e-3]},
     "gamma": {"uniform": [0.5, 0.9]},
     "batch_size": {"choice": [256, 512]},
     "n_step": {"randint": [1, 4]}}          # randint: low inclusive, high exclusive

Every ``eval_every`` env steps (the run's sync points: ``checkpoint_interval`` is
set to it, so the preset file below reproduces a trial exactly) the trial
evaluates its greedy policy on a fixed set of ``eval_trials`` trials and reports
``found_rate`` with the run folder as a Tune checkpoint (``ray.tune.report``);
ASHA stops the weaker trials at those points. A trial that fails (a killed
worker) is restarted by Tune (``FailureConfig``) from its last checkpoint
(``ray.tune.get_checkpoint``) and continues bit-for-bit (:mod:`learning.dqn.train`). An
interrupted search resumes with ``Tuner.restore``. The best trial that ran its
whole budget becomes a preset file (:mod:`learning.dqn.preset_file`).

Checked against Ray 2.61: ``ray.tune.report`` / ``get_checkpoint`` / ``RunConfig``
(the ``ray.train`` forms fail inside Tune trainables since 2.51).
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from learning.dqn.config import Preset, config_from_dict, config_to_dict, validate_config
from learning.dqn.preset_file import write_preset_file
from learning.dqn.presets import apply_overrides, get_preset
from learning.dqn.train import train
from learning.env_ids import EnvIdError, check_env_id
from learning.evaluation.harness import QPolicy, evaluate
from learning.experiments import runs
from learning.experiments.sweep import SweepError, init_ray
from sim.io.atomic import write_json_atomic
from sim.io.limits import (
    MAX_SEARCH_SAMPLES,
    MAX_SETTINGS_BYTES,
    MAX_SPACE_CHOICES,
    MAX_SPACE_FIELDS,
    MAX_TRIALS,
    check_count,
    read_json_file,
)

#: distribution -> number of arguments (Tune's functions of the same names)
KINDS = {"uniform": 2, "loguniform": 2, "randint": 2, "choice": None}
METRIC = "found_rate"


class TuneInterrupted(SweepError):
    """The search was stopped (Ctrl-C) before every trial ended; ``Tuner.restore`` resumes it."""


@dataclass(frozen=True)
class Search:
    """One search: the preset, what is drawn, the evaluation, the budgets."""

    preset: str
    space: dict[str, tuple[str, list[Any]]]  #: field -> (kind, arguments)
    samples: int  #: trials
    out: Path  #: Tune's storage: <out>/<name>/ holds the experiment and checkpoints
    name: str = "tune"
    steps: int | None = None  #: env steps per trial (None: the preset's budget)
    eval_every: int = 10_000  #: env steps between evaluations (= sync points)
    eval_trials: int = 100  #: greedy episodes per evaluation, fixed across trials
    eval_seed: int = 2024
    seed: int = 0  #: the search's sampling seed (and every trial's training seed)
    grace: int | None = None  #: ASHA grace period in env steps (None: 2 x eval_every)
    max_failures: int = 2  #: Tune restarts of a failed trial
    overrides: tuple[str, ...] = ()  #: fixed ``key=value`` settings for every trial (``--set``)

    def base_config(self) -> dict[str, Any]:
        cfg = apply_overrides(get_preset(self.preset).config, self.overrides)
        if self.steps is not None:
            cfg = dataclasses.replace(cfg, total_steps=self.steps, total_episodes=None)
        return config_to_dict(dataclasses.replace(cfg, seed=self.seed,
                                                  checkpoint_interval=self.eval_every))  # fmt: skip


def load_space(path: Path) -> dict[str, tuple[str, list[Any]]]:
    """The space file ``path`` as field -> (kind, args); SweepError naming file and field."""
    if not Path(path).is_file():
        raise SweepError(f"{path}: no such space file")
    raw = read_json_file(path, MAX_SETTINGS_BYTES, "a space file", SweepError)
    if not isinstance(raw, dict) or not raw:
        raise SweepError(f"{path}: a space is a non-empty object {{field: {{kind: args}}}}")
    check_count(f"{path}", len(raw), MAX_SPACE_FIELDS, f"a space of {len(raw)} fields", SweepError)
    space = {}
    for name, dist in raw.items():
        if not (isinstance(dist, dict) and len(dist) == 1 and next(iter(dist)) in KINDS):
            raise SweepError(
                f"{path}: {name}: expected {{kind: args}} with kind one of {', '.join(KINDS)}"
            )
        kind, args = next(iter(dist.items()))
        if name == "env_id" and isinstance(args, list):  # an id is data, never a module
            for env_id in args[:MAX_SPACE_CHOICES]:
                try:
                    check_env_id(env_id, f"{path}: env_id")
                except EnvIdError as exc:
                    raise SweepError(str(exc)) from None
        if not isinstance(args, list) or not args or (KINDS[kind] and len(args) != KINDS[kind]):
            raise SweepError(f"{path}: {name}: {kind} takes a list of {KINDS[kind] or 'choices'}")
        check_count(f"{path}: {name}", len(args), MAX_SPACE_CHOICES,
                    f"a choice of {len(args):,} values", SweepError)  # fmt: skip
        if kind != "choice" and not all(
            isinstance(a, int | float) and not isinstance(a, bool) for a in args
        ):
            raise SweepError(f"{path}: {name}: {kind} bounds must be numbers")
        if (kind != "choice" and not args[0] < args[1]) or (kind == "loguniform" and args[0] <= 0):
            raise SweepError(f"{path}: {name}: {kind} needs 0 < low < high" if kind == "loguniform"
                             else f"{path}: {name}: {kind} needs low < high")  # fmt: skip
        space[name] = (kind, args)
    return space


def check_search(search: Search) -> None:
    """SweepError unless every field exists and the space's corners are valid settings."""
    if not isinstance(search.samples, int) or search.samples < 1:
        raise SweepError(f"samples: expected an integer >= 1, got {search.samples!r}")
    check_count(
        "samples", search.samples, MAX_SEARCH_SAMPLES, f"{search.samples:,} trials", SweepError
    )
    check_count(
        "eval_trials", search.eval_trials, MAX_TRIALS, f"{search.eval_trials:,}", SweepError
    )
    base = config_from_dict(search.base_config())
    for name, (kind, args) in search.space.items():
        values = (
            args if kind == "choice" else [args[0], args[1] - 1 if kind == "randint" else args[1]]
        )
        for value in values:
            try:
                validate_config(apply_overrides(base, [f"{name}={json.dumps(value)}"]))
            except ValueError as exc:
                raise SweepError(f"space: {name}={value!r}: {exc}") from None
    if search.eval_every < base.num_envs:
        raise SweepError(
            f"--eval-every {search.eval_every} < the preset's num_envs {base.num_envs}"
        )


def _tune_space(space: dict[str, tuple[str, list[Any]]]) -> dict[str, Any]:
    from ray import tune

    return {name: getattr(tune, kind)(args) if kind == "choice" else getattr(tune, kind)(*args)
            for name, (kind, args) in space.items()}  # fmt: skip


def trial_config(base: dict[str, Any], params: dict[str, Any]):
    """The DQNConfig of a trial: the base with the drawn ``params``."""
    return apply_overrides(
        config_from_dict(base), [f"{k}={json.dumps(v)}" for k, v in params.items()]
    )


def _trainable(
    params: dict[str, Any], base: dict[str, Any], eval_trials: int, eval_seed: int
) -> None:
    """One Tune trial: train, report found_rate at each sync point, resume from Tune's checkpoint."""

    cfg = trial_config(base, params)
    # a scratch folder of our own: Tune syncs the trial folder in the background, which
    # would race the run's atomic writes; what lasts is what tune.report persists
    with tempfile.TemporaryDirectory(prefix="mjpath-trial-") as scratch:
        _run_trial(cfg, Path(scratch) / "run", eval_trials, eval_seed)


def _run_trial(cfg, run_dir: Path, eval_trials: int, eval_seed: int) -> None:
    from ray import tune

    checkpoint = tune.get_checkpoint()
    if checkpoint is not None:  # a restarted trial: the run folder of its last report
        with checkpoint.as_directory() as saved:
            shutil.copytree(saved, run_dir)

    def report(step: int, final: bool = False) -> None:
        policy, _ = QPolicy.from_checkpoint(str(run_dir / runs.CHECKPOINT_NAME))
        ev = evaluate(cfg.env_id, policy, trials=eval_trials, repeats=1, seed=eval_seed,
                      env_kwargs=cfg.env_kwargs)  # fmt: skip
        metrics = {METRIC: ev.found_path_rate, "collision_rate": ev.collision_rate,
                   "mean_return": ev.mean_return, "env_steps": step, "final": final,
                   "pid": os.getpid(), "resumed": checkpoint is not None}  # fmt: skip
        tune.report(metrics, checkpoint=tune.Checkpoint.from_directory(str(run_dir)))

    result = train(cfg, run_dir, resume=checkpoint is not None, on_sync=report)
    report(result.steps, final=True)


def asha_scheduler(budget: int, grace: int):
    """ASHA over env steps: at each rung (``grace`` x 2^k steps, up to ``budget``) a trial
    whose found rate is below the median of those that reached the rung is stopped."""
    from ray.tune.schedulers import ASHAScheduler

    return ASHAScheduler(
        time_attr="env_steps", max_t=budget, reduction_factor=2, grace_period=grace
    )


def run_search(
    search: Search, address: str | None = None, *, resume: bool = False
) -> dict[str, Any]:
    """Run (or with ``resume`` restore) ``search``; the summary, also ``<out>/<name>/search.json``."""
    try:
        check_search(search)
    except ValueError as exc:  # a bad --set
        raise SweepError(str(exc)) from None
    ray = init_ray(address)
    from ray import tune
    from ray.tune.search.basic_variant import BasicVariantGenerator

    from learning.experiments.tune_callbacks import ENDED_NAME, EndedTrials, ended_trials

    base = search.base_config()
    cfg = config_from_dict(base)
    trainable = tune.with_resources(
        tune.with_parameters(_trainable, base=base, eval_trials=search.eval_trials,
                             eval_seed=search.eval_seed),
        {"cpu": min(cfg.torch_threads, max(1, int(ray.cluster_resources().get("CPU", 1))))},
    )  # fmt: skip
    path = (search.out / search.name).resolve()
    if resume:
        if not tune.Tuner.can_restore(str(path)):
            raise SweepError(f"{path}: no Tune experiment to resume")
        tuner = tune.Tuner.restore(str(path), trainable=trainable, resume_errored=True)
    else:
        budget = cfg.total_steps or 10**12  # an episode budget ends the trial on its own
        asha = asha_scheduler(budget, min(budget, search.grace or 2 * search.eval_every))
        tuner = tune.Tuner(
            trainable,
            param_space=_tune_space(search.space),
            tune_config=tune.TuneConfig(metric=METRIC, mode="max", num_samples=search.samples,
                                        scheduler=asha, reuse_actors=True,
                                        search_alg=BasicVariantGenerator(random_state=search.seed)),
            run_config=tune.RunConfig(
                name=search.name, storage_path=str(search.out.resolve()), verbose=0,
                failure_config=tune.FailureConfig(max_failures=search.max_failures),
                checkpoint_config=tune.CheckpointConfig(num_to_keep=1),
                callbacks=[EndedTrials(str(path / ENDED_NAME))],
            ),
        )  # fmt: skip
    # one snapshot per report is what we ask for (num_to_keep=1); Tune's advice is noise here
    os.environ.setdefault("TUNE_WARN_EXCESSIVE_EXPERIMENT_CHECKPOINT_SYNC_THRESHOLD_S", "0")
    grid = tuner.fit()
    ended = ended_trials(path / ENDED_NAME)
    started = [r.metrics.get("trial_id") for r in grid if r.metrics]
    if len(grid) < search.samples or any(t not in ended for t in started):  # Tune caught a SIGINT
        raise TuneInterrupted(f"search interrupted; its state is in {path}: resume with --resume")
    trials = []
    for result in grid:
        m = result.metrics or {}
        trials.append({"params": result.config, "found_rate": m.get(METRIC), "env_steps": m.get("env_steps"),
                       "final": bool(m.get("final")), "mean_return": m.get("mean_return"),
                       "checkpoint": None if result.checkpoint is None else result.checkpoint.path,
                       "error": None if result.error is None else str(result.error).splitlines()[0][:200]})  # fmt: skip
    full = [t for t in trials if t["final"] and t["error"] is None]
    if not full:
        raise SweepError(
            f"search {search.name}: no trial ran its whole budget ({grid.num_errors} errored)"
        )
    best = max(full, key=lambda t: (t["found_rate"], t["mean_return"]))
    summary = {"preset": search.preset, "space": {k: {kind: a} for k, (kind, a) in search.space.items()},
               "samples": search.samples, "trials": trials, "best": best, "path": str(path)}  # fmt: skip
    write_json_atomic(path / "search.json", summary)
    return summary


def best_preset(search: Search, summary: dict[str, Any]) -> Preset:
    """The best trial of ``summary`` as a :class:`Preset` (its full config)."""
    cfg = trial_config(search.base_config(), summary["best"]["params"])
    drawn = ", ".join(f"{k}={v!r}" for k, v in summary["best"]["params"].items())
    return Preset(name=f"tuned-{search.preset}", config=cfg,
                  source=f"mjpath tune --preset {search.preset} ({search.samples} trials, ASHA)",
                  notes=f"drawn: {drawn}; found {summary['best']['found_rate']:.1%} on "
                        f"{search.eval_trials} trials (eval seed {search.eval_seed})")  # fmt: skip


def write_best(search: Search, summary: dict[str, Any], path: Path) -> Preset:
    preset = best_preset(search, summary)
    write_preset_file(
        path, preset, {k: summary["best"][k] for k in ("found_rate", "env_steps", "mean_return")}
    )
    return preset
