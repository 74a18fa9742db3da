"""A move_base-like navigation loop: global plan, local control, recovery, one outcome.

:class:`Navigator` is a state machine stepped by the caller at ``controller_frequency``
(simulated or wall time, seconds, supplied by the caller).  Each :meth:`Navigator.step`
mirrors one ``MoveBase::executeCycle``:

* **PLANNING**: the global planner runs (and, in CONTROLLING, again every
  ``1 / planner_frequency`` s; ``planner_frequency = 0`` plans only when needed).  A failure
  while PLANNING for longer than ``planner_patience`` (or more than ``max_planning_retries``
  attempts, when >= 0) triggers recovery (PLANNING_R); a failed re-plan while CONTROLLING
  keeps the old plan, as move_base does.
* **CONTROLLING**: the local controller turns the plan into a velocity.  When it reports the
  goal reached the outcome is ``reached``.  When it finds no valid command the robot stops
  and re-plans; after ``controller_patience`` s without a valid command, recovery
  (CONTROLLING_R).  With ``oscillation_timeout > 0`` a robot that has not moved
  ``oscillation_distance`` for that long also triggers recovery (OSCILLATION_R).
* **CLEARING**: the next recovery behaviour runs (default: conservative reset - clear the
  obstacle layers outside a square of ``conservative_reset_dist`` around the robot; rotate in
  place; aggressive reset - the same with ``4 x circumscribed radius``; rotate again), then
  back to PLANNING.  With no behaviour left the goal is aborted with move_base's reason.
* **Stale sensors** (move_base.cpp ``executeCycle``: ``if (!controller_costmap_ros_->
  isCurrent()) { publishZeroVelocity(); return false; }``): while an observation source of
  the controller costmap is past its ``expected_update_rate`` the command is zero and the
  state machine waits (the planner still runs, as move_base's planner thread does), with an
  event naming the sensors when the data goes stale and when it returns.  As in move_base
  an outage by itself never aborts: the robot waits.  The patience clocks keep running
  meanwhile (``last_valid_control``, the oscillation timer), so when the data returns and the
  controller fails at once, or ``oscillation_timeout`` has passed, recovery starts right
  away, exactly as move_base does after a long outage.  Only depthnav's ``time_limit_s``
  ends a goal during an outage (its reason names the sensors).

The pose comes from a :class:`Localizer` (ground truth or odometry now, AMCL later); the
costmaps and the global planner are reached through the small protocols below.  Frames: one
planar world frame for poses, plans and costmaps (m, rad); velocities in the base frame.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, Protocol, runtime_checkable

import numpy as np

from depthnav.core.errors import DepthnavError
from depthnav.localization.protocol import Localizer
from depthnav.nav.config import MoveBaseParams, RecoverySpec
from depthnav.nav.controllers.base import (
    ControlResult,
    LocalController,
    Twist2D,
    as_grid_view,
    as_pose,
)
from depthnav.nav.controllers.dwa import footprint_samples
from depthnav.nav.planners.base import GlobalPlanner

__all__ = [
    "GlobalPlannerLike",
    "Localizer",
    "NavCostmaps",
    "NavOutcome",
    "NavState",
    "NavStep",
    "Navigator",
    "rotation_collides",
]

log = logging.getLogger(__name__)


#: Deprecated alias (one release): the one planner protocol is
#: :class:`depthnav.nav.planners.base.GlobalPlanner` (``plan(costmap, start, goal)`` -> a
#: :class:`~depthnav.nav.planners.Path`; the navigator also accepts plain ``(N, 3)`` poses).
GlobalPlannerLike = GlobalPlanner


@runtime_checkable
class NavCostmaps(Protocol):
    """The two costmaps as the navigator needs them."""

    @property
    def global_costmap(self) -> Any: ...

    @property
    def local_costmap(self) -> Any: ...

    def clear_outside(self, pose: np.ndarray, reset_distance_m: float,
                      layer_names: Sequence[str]) -> None:
        """Reset the named obstacle layers (ROS default ("obstacles",); all obstacle layers when
        empty) of both costmaps
        outside the square of side ``reset_distance_m`` centred on the robot.

        Parameters
        ----------
        pose : ndarray, shape (3,)
            The robot's pose.
        reset_distance_m : float
            Side of the square, m.
        layer_names : sequence of str
            The obstacle layers to reset.
        """
        ...

    # optional: ``stale_sources(t_s) -> list`` (the controller costmap's observation sources
    # past their expected_update_rate, each with a ``name``); the navigator commands zero
    # velocity while it is not empty, as move_base does when the costmap is not current


class NavState(StrEnum):
    IDLE = "idle"
    PLANNING = "planning"
    CONTROLLING = "controlling"
    CLEARING = "clearing"
    DONE = "done"


@dataclass(frozen=True)
class NavOutcome:
    """How a goal ended: ``status`` "reached" or "aborted", with move_base's reason."""

    status: str
    reason: str
    t_s: float
    recoveries: tuple[str, ...] = ()

    @property
    def reached(self) -> bool:
        return self.status == "reached"


@dataclass(frozen=True)
class NavStep:
    """One cycle's result: the command to send, the state after the cycle, the outcome once
    the goal is over, the current plan and the controller's result (for recording)."""

    command: Twist2D
    state: NavState
    outcome: NavOutcome | None = None
    plan: np.ndarray | None = None
    control: ControlResult | None = None
    events: tuple[str, ...] = ()


def rotation_collides(pose: np.ndarray, angle_rad: float, footprint: Any, costmap: Any,
                      step_rad: float = 0.017) -> bool:
    """True when turning in place by ``angle_rad`` from ``pose`` puts the footprint outline
    on a lethal / unknown / off-map cell of ``costmap`` (RotateRecovery's check).

    Parameters
    ----------
    pose : ndarray, shape (3,)
        The robot's pose.
    angle_rad : float
        The turn, rad (signed).
    footprint : Footprint
        The robot's footprint.
    costmap : Costmap2D
        The costmap checked.
    step_rad : float
        Angular step of the check, rad.
    """
    grid = as_grid_view(costmap)
    fp = footprint_samples(footprint, grid.resolution_m)
    n = max(1, math.ceil(abs(angle_rad) / step_rad))
    th = pose[2] + np.linspace(0.0, angle_rad, n + 1)
    c, s = np.cos(th)[:, None], np.sin(th)[:, None]
    wx = pose[0] + c * fp[None, :, 0] - s * fp[None, :, 1]
    wy = pose[1] + s * fp[None, :, 0] + c * fp[None, :, 1]
    ix, iy = grid.world_to_cell(wx, wy)
    ny, nx = grid.costs.shape
    inside = (ix >= 0) & (iy >= 0) & (ix < nx) & (iy < ny)
    if not inside.all():
        return True
    return bool((grid.costs[iy, ix] >= 254).any())


class _Recovery:
    """A running recovery behaviour (instant clears, or a multi-cycle rotation)."""

    def __init__(self, spec: RecoverySpec, nav: Navigator, pose: np.ndarray) -> None:
        self.spec = spec
        self.nav = nav
        self.done = False
        self.start_yaw = pose[2]
        self.turned = 0.0
        self.prev_yaw = pose[2]
        if spec.kind == "clear":
            nav.costmaps.clear_outside(pose, spec.reset_distance_m, spec.layer_names)
            self.done = True

    def step(self, pose: np.ndarray, velocity: np.ndarray, dt: float) -> Twist2D:
        """RotateRecovery: turn CCW a full circle, v = sqrt(2 a left), stop before a hit."""
        mb = self.nav.params
        d = (pose[2] - self.prev_yaw + math.pi) % (2 * math.pi) - math.pi
        self.turned += d
        self.prev_yaw = pose[2]
        left = 2.0 * math.pi - self.turned
        if left <= 0.05:
            self.done = True
            return Twist2D()
        if rotation_collides(pose, left, self.nav.footprint, self.nav.costmaps.local_costmap):
            self.nav._event(f"{self.spec.name}: rotating in place would collide, stopped")
            self.done = True
            return Twist2D()
        w = min(mb.rotate_max_vel_radps, math.sqrt(2.0 * mb.rotate_acc_lim_radps2 * left))
        w = max(w, self.nav.min_rot_vel_radps)
        return Twist2D(0.0, 0.0, w)


class Navigator:
    """move_base: one goal at a time, stepped at the controller frequency.

    Parameters
    ----------
    params : MoveBaseParams
    planner : GlobalPlanner
    controller : LocalController
    costmaps : NavCostmaps
    footprint : sequence of (x, y)
        Robot polygon in the base frame (for the rotate recovery's collision check).
    min_rot_vel_radps : float
        Slowest rotation the rotate recovery commands (the local planner's min_vel_theta).
    time_limit_s : float or None
        Abort a goal after this long (a simulated run's safety net; move_base has none).
    """

    def __init__(self, params: MoveBaseParams, planner: GlobalPlanner,
                 controller: LocalController, costmaps: NavCostmaps, footprint: Any, *,
                 min_rot_vel_radps: float = 0.0, time_limit_s: float | None = None,
                 on_event: Callable[[float, str], None] | None = None) -> None:
        self.params = params
        self.planner = planner
        self.controller = controller
        self.costmaps = costmaps
        self.footprint = footprint
        self.min_rot_vel_radps = float(min_rot_vel_radps)
        self.time_limit_s = time_limit_s
        self.on_event = on_event
        self.state = NavState.IDLE
        self.goal: np.ndarray | None = None
        self.plan: np.ndarray | None = None
        self.events: list[tuple[float, str]] = []
        self._cycle_events: list[str] = []
        self._t = 0.0

    # ---------------------------------------------------------------- goal handling
    def set_goal(self, goal: Any, t_s: float) -> None:
        """Start the new ``goal`` (x, y, yaw) at time ``t_s`` (preempts the current one)."""
        self.goal = as_pose(goal)
        self.controller.reset()
        self.state = NavState.PLANNING
        self.plan = None
        self.t_goal = float(t_s)
        self.last_valid_plan = float(t_s)
        self.last_valid_control = float(t_s)
        self.last_oscillation_reset = float(t_s)
        self.oscillation_pose: np.ndarray | None = None
        self.next_plan_t = float(t_s)
        self.planning_retries = 0
        self.recovery_index = 0
        self.recovery_trigger: str | None = None
        self.recoveries_run: list[str] = []
        self._recovery: _Recovery | None = None
        self._stale_names: tuple[str, ...] = ()
        self.stale_since = float(t_s)
        self._last_t = float(t_s)
        self._event(f"new goal ({self.goal[0]:.2f}, {self.goal[1]:.2f}, {self.goal[2]:.2f})",
                    t_s)

    def _event(self, text: str, t_s: float | None = None) -> None:
        t = self._t if t_s is None else t_s
        self.events.append((t, text))
        self._cycle_events.append(text)
        log.info("t=%.2f s: %s", t, text)
        if self.on_event is not None:
            self.on_event(t, text)

    def _finish(self, status: str, reason: str, t_s: float) -> NavStep:
        self.state = NavState.DONE
        self._event(f"goal {status}: {reason}", t_s)
        out = NavOutcome(status, reason, t_s - self.t_goal, tuple(self.recoveries_run))
        self.outcome = out
        return NavStep(Twist2D(), NavState.DONE, out, self.plan, None, self._take_events())

    def _take_events(self) -> tuple[str, ...]:
        ev = tuple(self._cycle_events)
        self._cycle_events.clear()
        return ev

    # ---------------------------------------------------------------- planning
    def _make_plan(self, pose: np.ndarray, t_s: float) -> bool:
        assert self.goal is not None
        try:
            result = self.planner.plan(self.costmaps.global_costmap, tuple(pose),
                                       tuple(self.goal))
            plan = np.array(getattr(result, "poses", result), dtype=float)
        except DepthnavError as err:
            self.planning_retries += 1
            log.debug("planning failed: %s", err)
            self._last_plan_error = str(err)
            return False
        if plan.ndim != 2 or len(plan) == 0:
            self.planning_retries += 1
            self._last_plan_error = "empty plan"
            return False
        if plan.shape[1] == 2:
            plan = np.column_stack([plan, np.full(len(plan), self.goal[2])])
        plan = plan[:, :3]
        plan[-1, 2] = self.goal[2]  # global_planner appends the goal pose itself
        self.plan = plan
        self.last_valid_plan = t_s
        self.planning_retries = 0
        if self.recovery_trigger == "planning":
            self.recovery_index = 0
        return True

    # ---------------------------------------------------------------- the cycle
    def step(self, t_s: float, pose: Any, velocity: Any) -> NavStep:
        """One move_base cycle at time ``t_s`` with the localised ``pose`` and base
        ``velocity``.
        """
        if self.state in (NavState.IDLE, NavState.DONE) or self.goal is None:
            return NavStep(Twist2D(), self.state, getattr(self, "outcome", None))
        self._t = t_s
        pose = as_pose(pose)
        vel = np.asarray(velocity, dtype=float).reshape(-1)[:3]
        dt = max(t_s - self._last_t, 1e-6)
        self._last_t = t_s
        mb = self.params
        if self.time_limit_s is not None and t_s - self.t_goal > self.time_limit_s:
            why = (f" while sensor data was out of date ({', '.join(self._stale_names)})"
                   if self._stale_names else "")
            return self._finish("aborted",
                                f"time limit of {self.time_limit_s:g} s exceeded{why}", t_s)

        # oscillation bookkeeping
        if self.oscillation_pose is None or math.hypot(
                *(pose[:2] - self.oscillation_pose[:2])) >= mb.oscillation_distance_m:
            self.last_oscillation_reset = t_s
            self.oscillation_pose = pose.copy()
            if self.recovery_trigger == "oscillation":
                self.recovery_index = 0

        # move_base executeCycle: "Sensor data is out of date, we're not going to allow
        # commanding of the base for safety" -- the controller costmap is not current
        stale = self._stale(t_s)

        # the planner "thread" (in move_base it runs on while the data is stale)
        if self.state == NavState.PLANNING or (
            self.state == NavState.CONTROLLING and mb.planner_frequency_hz > 0
            and t_s >= self.next_plan_t
        ):
            ok = self._make_plan(pose, t_s)
            if mb.planner_frequency_hz > 0:
                self.next_plan_t = t_s + 1.0 / mb.planner_frequency_hz
            if ok and self.state == NavState.PLANNING:
                self.state = NavState.CONTROLLING
            elif not ok and self.state == NavState.PLANNING:
                late = t_s > self.last_valid_plan + mb.planner_patience_s
                tries = mb.max_planning_retries >= 0 and \
                    self.planning_retries > mb.max_planning_retries
                if late or tries:
                    self._event(f"no plan for {t_s - self.last_valid_plan:.1f} s "
                                f"({getattr(self, '_last_plan_error', '')}): recovery")
                    self.state = NavState.CLEARING
                    self.recovery_trigger = "planning"
                return NavStep(Twist2D(), self.state, None, self.plan, None, self._take_events())

        if stale:  # zero velocity; the state machine (control, recoveries) waits
            return NavStep(Twist2D(), self.state, None, self.plan, None, self._take_events())

        if self.state == NavState.CONTROLLING:
            if (mb.oscillation_timeout_s > 0
                    and t_s > self.last_oscillation_reset + mb.oscillation_timeout_s):
                self._event("robot oscillating: recovery")
                self.state = NavState.CLEARING
                self.recovery_trigger = "oscillation"
            else:
                return self._control(t_s, pose, vel)

        if self.state == NavState.CLEARING:
            return self._clear(t_s, pose, vel, dt)
        return NavStep(Twist2D(), self.state, None, self.plan, None, self._take_events())

    def _stale(self, t_s: float) -> bool:
        """True while the costmaps' ``stale_sources(t_s)`` (the controller costmap's
        observation sources past their ``expected_update_rate``) is not empty; an event
        naming the sensors when the data goes stale and when it is current again."""
        fn = getattr(self.costmaps, "stale_sources", None)
        stale = list(fn(t_s)) if fn is not None else []
        names = tuple(sorted(str(getattr(s, "name", s)) for s in stale))
        if names != self._stale_names:
            if names:
                self.stale_since = t_s if not self._stale_names else self.stale_since
                self._event("sensor data out of date ("
                            + "; ".join(str(s) for s in stale)
                            + "): commanding zero velocity")
                log.warning("t=%.2f s: sensor data out of date (%s): not commanding the base",
                            t_s, ", ".join(names))
            else:
                self._event(f"sensor data current again after {t_s - self.stale_since:.2f} s "
                            f"({', '.join(self._stale_names)}): resuming")
            self._stale_names = names
        return bool(names)

    def _control(self, t_s: float, pose: np.ndarray, vel: np.ndarray) -> NavStep:
        mb = self.params
        assert self.plan is not None
        res = self.controller.compute_command(pose, vel, self.plan, self.costmaps.local_costmap)
        if res.goal_reached:
            return self._finish("reached", "Goal reached.", t_s)
        if res.ok:
            self.last_valid_control = t_s
            if self.recovery_trigger == "controlling":
                self.recovery_index = 0
            return NavStep(res.command, self.state, None, self.plan, res, self._take_events())
        if t_s > self.last_valid_control + mb.controller_patience_s:
            self._event(f"no valid control for {t_s - self.last_valid_control:.1f} s "
                        f"({res.reason}): recovery")
            self.state = NavState.CLEARING
            self.recovery_trigger = "controlling"
        else:  # back to planning right away, stopped
            self.last_valid_plan = t_s
            self.planning_retries = 0
            self.state = NavState.PLANNING
        return NavStep(Twist2D(), self.state, None, self.plan, res, self._take_events())

    def _clear(self, t_s: float, pose: np.ndarray, vel: np.ndarray, dt: float) -> NavStep:
        mb = self.params
        if self._recovery is None:
            if not mb.recovery_behavior_enabled or self.recovery_index >= len(
                    mb.recovery_behaviors):
                reason = {
                    "controlling": "Failed to find a valid control. Even after executing "
                                   "recovery behaviors.",
                    "planning": "Failed to find a valid plan. Even after executing recovery "
                                "behaviors.",
                    "oscillation": "Robot is oscillating. Even after executing recovery "
                                   "behaviors.",
                }.get(self.recovery_trigger or "", "Aborting.")
                return self._finish("aborted", reason, t_s)
            spec = mb.recovery_behaviors[self.recovery_index]
            self._event(f"recovery {self.recovery_index + 1}/{len(mb.recovery_behaviors)}: "
                        f"{spec.name}")
            self.recoveries_run.append(spec.name)
            self._recovery = _Recovery(spec, self, pose)
        cmd = Twist2D()
        if not self._recovery.done:
            cmd = self._recovery.step(pose, vel, dt)
        if self._recovery.done:
            self._recovery = None
            self.last_oscillation_reset = t_s
            self.last_valid_plan = t_s
            self.planning_retries = 0
            self.state = NavState.PLANNING
            self.recovery_index += 1
            self.controller.reset()
        return NavStep(cmd, self.state, None, self.plan, None, self._take_events())

