"""The one flight loop: any vehicle along its reference in ``mj_step``, and what it records.

:func:`fly` runs a :class:`FlightVehicle` from rest at its start until its reference
has arrived and it has settled at the goal, or until the time allowed after the
reference's arrival runs out. Every physics step it records the time, asks the vehicle
for its control (the vehicle records its own state), notes the first time at the goal,
samples the clearance, and after ``mj_step`` collects the vehicle's penetrating contacts;
MuJoCo's divergence warning (``mjWARN_BADQACC``: NaN accelerations, the state reset)
stops the flight. What the loop measures is a :class:`FlightLog`; each vehicle turns it
and its own records into its report (:mod:`sim.flight.replay` for the point mass,
:mod:`sim.flight.replay_quadrotor` for the rotor-level quadrotor,
:mod:`sim.arm.replay` for the arm's servos).

A new vehicle is a small object with the attributes and methods of
:class:`FlightVehicle`; the loop never looks inside it. Deterministic: same vehicle,
same bytes.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, Protocol

import mujoco
import numpy as np

from sim.core.mjutil import MujocoWarning, raise_on_warnings, warnings_of
from sim.core.probes import CONTACT_TOLERANCE
from sim.flight.wind import FlightWind

#: The ``min_clearance`` (m) of a flight with nothing to measure it against (a scene
#: without obstacles): :meth:`sim.core.world.World.clearance`'s default cap, so a report's
#: figure reads "nothing within 10 m" either way. Kept finite on purpose: reports are
#: JSON, and reliability means average it.
NO_OBSTACLES_CLEARANCE = 10.0

#: Physics steps between two looks at MuJoCo's divergence warning counter.
DIVERGENCE_CHECK_EVERY = 50


class ReplayError(ValueError):
    """A path cannot be flown as given (malformed, or not starting at the start)."""


class OnWarning(StrEnum):
    """What a MuJoCo warning counter does to a flight."""

    RAISE = "raise"  # stop with sim.core.mjutil.MujocoWarning
    RECORD = "record"  # finish (or stop at the first NaN) and list it in the report


@dataclass(frozen=True)
class Contact:
    """One contact of the vehicle with something it must not touch, at one physics step.

    Attributes:
        t: simulation time (s).
        geom1, geom2: MuJoCo geom names (the vehicle's and the obstacle's, either order).
        depth: penetration depth (m, > 0).
        pos: contact point (m).
    """

    t: float
    geom1: str
    geom2: str
    depth: float
    pos: tuple[float, float, float]

    def to_dict(self) -> dict[str, Any]:
        return {
            "t": self.t,
            "geom1": self.geom1,
            "geom2": self.geom2,
            "depth": self.depth,
            "pos": list(self.pos),
        }


class FlightVehicle(Protocol):
    """What :func:`fly` needs of a vehicle; its reference, records and report are its own.

    Attributes:
        name: how warnings name the flight (``"replay"``, ``"arm replay"``, ...).
        model, data: the MuJoCo model and data it flies in.
        actuators: where in ``data.ctrl`` its control goes (ids or a slice).
        duration: time (s) at which its reference arrives, at rest, at the goal.
        goal_tolerance: it is at the goal within this distance (m).
        measures_clearance: False when there is nothing to measure a clearance
            against; the log then reports :data:`NO_OBSTACLES_CLEARANCE`.
    """

    name: str
    model: mujoco.MjModel
    data: mujoco.MjData
    actuators: Any
    duration: float
    goal_tolerance: float
    measures_clearance: bool

    def reset(self, steps: int) -> None:
        """At rest at its start, room for ``steps`` records, the reference sampled."""

    def observe(self, step: int) -> tuple[np.ndarray, float]:
        """Record the state as record ``step``; its control for the next physics step and
        the squared distance (m^2) of its goal point to the goal."""

    def speed2(self, step: int) -> float:
        """Squared speed of record ``step`` that must fall below the settle speed."""

    def clearance(self, step: int) -> float:
        """Signed distance (m) to anything it may hit, in the state of record ``step``."""

    def counts(self, g1: int, g2: int) -> bool:
        """Whether a contact between geoms ``g1`` and ``g2`` is the vehicle's collision."""

    def after_step(self) -> None:
        """Called after each ``mj_step`` (to integrate what the report needs)."""


@dataclass(frozen=True)
class FlightLog:
    """What :func:`fly` measured; the vehicle's own records hold the rest.

    Attributes:
        steps: number of records ``T`` (the vehicle's records ``0 .. T-1`` are valid).
        t: ``(T,)`` time (s) of each record, one per physics step, 0 first.
        time_to_goal: first time (s) within ``goal_tolerance`` of the goal (nan if never).
        min_clearance: smallest clearance (m) sampled along the flight and at its last
            record, lowered to minus the deepest contact; :data:`NO_OBSTACLES_CLEARANCE`
            when the vehicle measures none.
        contacts: every contact the vehicle ``counts`` deeper than ``CONTACT_TOLERANCE``.
        warnings: MuJoCo warning counters that fired (empty when clean).
        wall_s: wall-clock time (s) of the loop.
    """

    steps: int
    t: np.ndarray
    time_to_goal: float
    min_clearance: float
    contacts: tuple[Contact, ...]
    warnings: dict[str, int]
    wall_s: float


def append_contacts(
    data: mujoco.MjData,
    model: mujoco.MjModel,
    counts: Callable[[int, int], bool],
    out: list[Contact],
) -> None:
    """Append this step's penetrating contacts (deeper than ``CONTACT_TOLERANCE``) between
    geoms ``g1, g2`` for which ``counts(g1, g2)`` holds."""
    for i in range(data.ncon):  # usually 0: free motion has no contacts
        c = data.contact[i]
        if c.dist >= -CONTACT_TOLERANCE:
            continue
        g1, g2 = int(c.geom[0]), int(c.geom[1])
        if not counts(g1, g2):
            continue
        out.append(
            Contact(
                float(data.time),
                model.geom(g1).name,
                model.geom(g2).name,
                float(-c.dist),
                (float(c.pos[0]), float(c.pos[1]), float(c.pos[2])),
            )
        )


def fly(
    vehicle: FlightVehicle,
    *,
    settle_speed: float,
    extra_time: float,
    clearance_every: int,
    on_warning: OnWarning,
    wind: FlightWind | None = None,
) -> FlightLog:
    """Fly ``vehicle`` from rest along its reference with ``mj_step``.

    Args:
        vehicle: the vehicle, built for this flight (see :class:`FlightVehicle`).
        settle_speed: the flight ends early once the reference has arrived and the
            vehicle is at the goal with ``speed2 <= settle_speed**2``.
        extra_time: time (s) allowed after the reference arrives before giving up.
        clearance_every: sample the clearance every this many physics steps (and at
            the last record).
        on_warning: raise on a MuJoCo warning, or record it (a divergence still stops
            the flight: nothing after it is real).
        wind: gusts pushing the vehicle (:class:`sim.flight.wind.FlightWind`), or None.

    Raises:
        MujocoWarning: a MuJoCo warning fired and ``on_warning`` is RAISE.
    """
    model, data = vehicle.model, vehicle.data
    dt = float(model.opt.timestep)
    duration = vehicle.duration
    max_steps = math.ceil((duration + extra_time) / dt)
    vehicle.reset(max_steps + 1)
    tol2, settle2 = vehicle.goal_tolerance**2, settle_speed**2

    if wind is not None:
        wind.start(model, data)
    try:
        log = _loop(vehicle, data, model, max_steps, duration, tol2, settle2, clearance_every,
                    on_warning, wind)  # fmt: skip
    finally:
        if wind is not None:
            wind.stop(model, data)
    return log


def _loop(vehicle, data, model, max_steps, duration, tol2, settle2, clearance_every, on_warning,
          wind) -> FlightLog:  # fmt: skip
    """:func:`fly`'s physics loop, between the wind's start and stop."""
    t_rec = np.empty(max_steps + 1)
    contacts: list[Contact] = []
    min_clearance = math.inf
    time_to_goal = math.nan
    measures = vehicle.measures_clearance
    observe, clearance, counts = vehicle.observe, vehicle.clearance, vehicle.counts
    after_step, act = vehicle.after_step, vehicle.actuators
    badqacc = mujoco.mjtWarning.mjWARN_BADQACC
    wall0 = time.perf_counter()
    n = 0
    for step in range(max_steps + 1):
        ctrl, d2 = observe(step)
        t = data.time
        t_rec[step] = t
        n += 1
        if d2 <= tol2 and math.isnan(time_to_goal):
            time_to_goal = float(t)
        if step % clearance_every == 0 and measures:
            min_clearance = min(min_clearance, clearance(step))
        if t >= duration and d2 <= tol2 and vehicle.speed2(step) <= settle2:
            break
        if step == max_steps:
            break
        data.ctrl[act] = ctrl
        if wind is not None:
            wind.before_step(step, data)
        mujoco.mj_step(model, data)
        after_step()
        append_contacts(data, model, counts, contacts)
        if step % DIVERGENCE_CHECK_EVERY == 0 and data.warning[badqacc].number:
            if on_warning is OnWarning.RAISE:
                raise_on_warnings(data, vehicle.name)
            break  # NaN accelerations: MuJoCo reset the state; nothing after is real
    wall = time.perf_counter() - wall0
    found = warnings_of(data)
    if found and on_warning is OnWarning.RAISE:
        raise MujocoWarning(f"MuJoCo warnings ({vehicle.name}): {found} at t={data.time:.4f} s")
    # the last record, not the data: after a divergence MuJoCo has reset the state
    if measures:
        min_clearance = min(min_clearance, clearance(n - 1))
    else:
        min_clearance = NO_OBSTACLES_CLEARANCE
    if contacts:
        # the clearance is sampled; a contact is a measured penetration, so use it
        min_clearance = min(min_clearance, -max(c.depth for c in contacts))
    return FlightLog(
        steps=n,
        t=t_rec[:n].copy(),
        time_to_goal=time_to_goal,
        min_clearance=float(min_clearance),
        contacts=tuple(contacts),
        warnings=found,
        wall_s=wall,
    )


def polyline_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance (m) of each of ``points`` (T, 3) to the polyline ``(K, 3)`` -> ``(T,)``."""
    points = np.asarray(points, dtype=np.float64)
    polyline = np.asarray(polyline, dtype=np.float64)
    if len(polyline) == 1:
        return np.linalg.norm(points - polyline[0], axis=1)
    best = np.full(len(points), np.inf)
    for a, b in itertools.pairwise(polyline):
        ab = b - a
        denom = float(ab @ ab)
        s = np.zeros(len(points)) if denom == 0 else np.clip((points - a) @ ab / denom, 0, 1)
        best = np.minimum(best, np.linalg.norm(points - (a + s[:, None] * ab), axis=1))
    return best


class FlightFigures:
    """What every flight report derives from its own fields (``contacts``, ``t`` (s),
    ``wall_s``): the UAV's and the arm's report dataclasses inherit it."""

    @property
    def collided(self) -> bool:
        """True when the flight touched an obstacle."""
        return len(self.contacts) > 0

    @property
    def sim_time(self) -> float:
        """Simulated time (s)."""
        return float(self.t[-1])

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_time / self.wall_s if self.wall_s > 0 else math.inf


def flight_summary(report: Any) -> dict[str, Any]:
    """The scalar figures every flight report shares, JSON-ready, in the reports' key order.

    ``report`` has the fields of :class:`sim.flight.report.ReplayReport`'s summary
    (``reached_goal``, ``collided``, ``time_to_goal`` (s, nan when never), deviations and
    clearance (m), ``contacts``, ``warnings``, ``duration``, ``sim_time``, ``wall_s``,
    ``realtime_factor``); the arm's report has them too.
    """
    ttg = report.time_to_goal
    return {
        "reached_goal": report.reached_goal,
        "collided": report.collided,
        "time_to_goal": None if math.isnan(ttg) else ttg,
        "rms_deviation": report.rms_deviation,
        "max_deviation": report.max_deviation,
        "min_clearance": report.min_clearance,
        "n_contacts": len(report.contacts),
        "max_contact_depth": max((c.depth for c in report.contacts), default=0.0),
        "warnings": dict(report.warnings),
        "planned_duration": report.duration,
        "sim_time": report.sim_time,
        "wall_s": report.wall_s,
        "realtime_factor": report.realtime_factor,
    }
