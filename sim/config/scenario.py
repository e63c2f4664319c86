"""Scenario files: TOML -> typed, validated, immutable configuration.

The contract (field names and units) is the architecture page's "Scenario TOML". Every
field except ``name`` and ``duration`` has a default. Bad input raises
:class:`ScenarioError`, whose lines each name the file, the field and the
problem, e.g. ``bad.toml: push[0].impulse: must be > 0 (got -3.0)``. Every number is
finite and inside the physical range :mod:`pushsim.sim.config.bounds` gives, with its reason.

Gait clock: step ``k`` occupies ``[start + k*step_time, start + (k+1)*step_time)``,
double support first, then single support while the other foot swings; step 0
swings ``first_swing`` and the feet alternate.
"""

from __future__ import annotations

import math
import os
import sys
import tomllib
from collections.abc import Iterable, Mapping
from contextvars import ContextVar
from pathlib import Path
from typing import Annotated, Any, Literal, Self

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from pushsim.sim.config import bounds
from pushsim.sim.config.bounds import CONTROL_TICK
from pushsim.sim.config.controller import settings_models
from pushsim.sim.config.resources import builtin_scenarios

Response = Literal["none", "zmp", "footstep"]
# Set while a scenario validates: nested tables then raise pydantic's own error, which the
# outermost call turns into one ScenarioError with every field's path.
_VALIDATING: ContextVar[bool] = ContextVar("pushsim_validating", default=False)
# The robot's body names while a scenario validates (None: not checked); a context variable
# rather than pydantic's validation context, which does not reach nested tables' __init__.
_BODIES: ContextVar[frozenset[str] | None] = ContextVar("pushsim_bodies", default=None)
Side = Literal["left", "right"]
Model = Literal["mujoco", "lip"]  # the plant (pushsim.sim.plants.plant)
Solver = Literal["osqp", "daqp"]  # the planner's QP solver
Preset = Literal["ideal", "realistic"]  # the robot's realism preset (pushsim.sim.robot.realism)
PushPhase = Literal["single_support", "double_support"]  # the part of a step a push is in
Profile = Literal["half_sine", "constant"]  # a push's force profile


def _list_to_tuple(value: Any) -> Any:
    """TOML arrays arrive as lists; the frozen config stores tuples."""
    return tuple(value) if isinstance(value, list) else value


def _vec3(value: Any) -> Any:
    if isinstance(value, list | tuple) and len(value) != 3:
        raise ValueError(f"must have 3 components [x, y, z] (got {list(value)})")
    return _list_to_tuple(value)


Vec3 = Annotated[tuple[float, float, float], BeforeValidator(_vec3)]
PositiveFloat = Annotated[float, Field(gt=0.0)]


class _Frozen(BaseModel):
    """Frozen, strict, no unknown keys, finite floats; built in code, fails as a file would."""

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True, allow_inf_nan=False)

    def __init__(self, **data: Any) -> None:
        if _VALIDATING.get():  # a nested table: the outermost call reports
            super().__init__(**data)
            return
        token = _VALIDATING.set(True)
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise ScenarioError(_lines(exc, f"{type(self).__name__}(...)")) from None
        finally:
            _VALIDATING.reset(token)


class Command(_Frozen):
    """Walking command, held from ``t`` until the next command.

    Attributes:
        t: Time the command takes effect [s].
        vx: Forward velocity [m/s].
        vy: Lateral velocity [m/s], positive to the left.
        yaw_rate: Turning rate [rad/s], positive counter-clockwise.
    """

    t: Annotated[float, Field(ge=0.0)] = 0.0
    vx: float = 0.0
    vy: float = 0.0
    yaw_rate: float = 0.0


class Gait(_Frozen):
    """Step timing and commands (the gait clock: the module docstring).

    Attributes:
        start: Time the first step begins [s]; the robot stands before it.
        step_time: Duration of one step, double plus single support [s].
        double_support_time: Double-support part of each step [s].
        first_swing: Foot that swings in step 0.
        steps: Number of steps to take, then stand; None walks to the end of the run.
        commands: Piecewise-constant velocity commands in time order.
    """

    start: Annotated[float, Field(ge=0.0, le=bounds.MAX_DURATION)] = 1.0
    step_time: Annotated[float, Field(ge=bounds.STEP_TIME[0], le=bounds.STEP_TIME[1])] = 0.75
    double_support_time: Annotated[float, Field(ge=bounds.MIN_DOUBLE_SUPPORT)] = 0.25
    first_swing: Side = "left"
    steps: Annotated[int, Field(ge=0)] | None = None
    commands: Annotated[tuple[Command, ...], BeforeValidator(_list_to_tuple)] = (Command(),)

    @model_validator(mode="after")
    def _check(self) -> Self:
        for name in ("step_time", "double_support_time"):
            if not bounds.whole_ticks(getattr(self, name)):
                raise ValueError(f"@{name}: must be a whole number of control ticks of "
                                 f"{bounds.CONTROL_TICK:g} s (got {getattr(self, name):g})")
        if self.double_support_time > 0.5 * self.step_time + 1e-12:
            raise ValueError(
                f"@double_support_time: must be at most half of step_time = "
                f"{self.step_time:g} (got {self.double_support_time:g})"
            )
        T = self.step_time
        for i, c in enumerate(self.commands):
            step = bounds.step_of(c.vx, c.vy, T)
            if step > bounds.MAX_STEP + 1e-12:
                raise ValueError(
                    f"@commands[{i}]: vx = {c.vx:g}, vy = {c.vy:g} m/s put each landing "
                    f"{step:.3g} m from its stance foot in {T:g} s steps; the step region "
                    f"allows {bounds.MAX_STEP:.3f} m (sim/config/bounds.py)")
            if abs(c.yaw_rate) * T > bounds.MAX_TURN_PER_STEP + 1e-12:
                raise ValueError(
                    f"@commands[{i}].yaw_rate: turns each step by {abs(c.yaw_rate) * T:.3g} rad;"
                    f" at most {bounds.MAX_TURN_PER_STEP:g} rad (sim/config/bounds.py; got "
                    f"{c.yaw_rate:g} rad/s)")
        times = [c.t for c in self.commands]
        for i in range(1, len(times)):
            if times[i] <= times[i - 1]:
                raise ValueError(
                    f"@commands[{i}].t: commands must be in increasing time order "
                    f"(got {times[i]:g} after {times[i - 1]:g})"
                )
        return self

    @property
    def single_support_time(self) -> float:
        """Single-support (swing) part of each step [s]."""
        return self.step_time - self.double_support_time

    def step_start(self, k: int) -> float:
        """Start time of step ``k`` [s]."""
        return self.start + k * self.step_time

    def time_in(self, k: int, at: float, phase: PushPhase = "single_support") -> float:
        """The time [s] a fraction ``at`` (0 to 1) into step ``k``'s swing or double support.

        The gait clock's definition of a moment of a step, which a push given by ``step``
        and ``at`` and every map cell (:func:`pushsim.sim.experiments.pushmap.phase_time`)
        use: double support lasts ``[start_k, start_k + double_support_time)``, the swing
        the rest of the step.
        """
        t0 = self.step_start(k)
        if phase == "double_support":
            return t0 + at * self.double_support_time
        return t0 + self.double_support_time + at * self.single_support_time

    def heading_at(self, t: float) -> float:
        """The nominal heading [rad] at ``t``: the yaw of the gait's nominal footsteps.

        Each step turns by its command's ``yaw_rate`` times ``step_time`` (the last step
        of a counted gait, which stops, by nothing; planner.gait's landing heuristic); the
        heading at ``t`` is the sum over the steps begun before ``t``'s step, 0 before the
        first. The heading a ``frame = "heading"`` push's direction is taken in.
        """
        T = self.step_time
        k = math.floor((t - self.start) / T + 1e-9)
        yaw = 0.0
        for j in range(max(0, k)):
            if self.steps is not None and j >= self.steps - 1:
                break
            t_j = self.step_start(j)
            rate = 0.0
            for c in self.commands:  # the command in force at the step's start
                if c.t <= t_j:
                    rate = c.yaw_rate
            yaw += rate * T
        return yaw


class PlannerOptions(_Frozen):
    """Options of the ZMP/footstep QP (paper section IV).

    Attributes:
        footstep_optimization: False re-plans the ZMP only (footsteps fixed).
        degree: Degree n of each ZMP polynomial piece (13); the paper uses 9.
        pieces_per_step: Polynomial pieces per step (the paper: 2, DS and SS).
        horizon_steps: Steps planned after the current phase.
        mu: l2 weight on footstep change (35) [1/m²], relative to the ZMP smoothness cost.
        epsilon: l1 weight on footstep change (35) [1/m]; makes small pushes change no step
            (1e1 lets the smoothness cost move feet with no push at all; see planner.qp).
        solver: QP backend.
        timing: Step timing: when the strict QP has no solution on the gait
            clock in force, the step in force may be re-timed (planner/README.md, "Step
            timing"); off by default, the paper's fixed clock. ``--strategy timing``.
        min_swing, max_swing: Bounds of a re-timed single support [s].
        min_double_support: Least length of a re-timed double support [s].
        speed_up_only: Re-timing only ever shortens the single support in force (IHMC's
            swing speed-up); off, a longer one is tried too, nearest first. On in the
            strategies ``fast`` and ``all``.
        crossover: Crossover steps: when no clock has a solution, the
            landing may cross in front of or behind the stance foot (planner/README.md,
            "Crossover steps"); off by default. ``--strategy timing+crossover``.
        crossover_clearance: Least gap between the soles along the stance foot [m].
        max_crossing: Farthest past the stance ankle a crossed foot lands [m].
        step_region: Where a landing may be: ``"paper"``, the octagon of 0.4 m about the
            stance ankle; ``"kinematic"``, the octagon inscribed in the legs' reach at the
            gait's height, about the point a hips' spacing across, and within one leg's
            reach of the swing hip at touch-down (:mod:`pushsim.sim.robot.step_region`;
            0.5 m and 0.25 m on this robot).
        capture_steps: Landings the QP may change: 1, the paper's (the next one); 2,
            the one after it as well, on top of it (multi-step capture, beyond the paper;
            planner/README.md, "Multi-step capture"). On in the strategy ``capture``.
    """

    footstep_optimization: bool = True
    degree: Annotated[int, Field(ge=3, le=9)] = 9
    pieces_per_step: Annotated[int, Field(ge=2, le=4)] = 2
    horizon_steps: Annotated[int, Field(ge=1, le=6)] = 2
    mu: PositiveFloat = 1.0e3
    epsilon: Annotated[float, Field(ge=0.0)] = 1.0e3
    solver: Solver = "daqp"
    timing: bool = False
    min_swing: Annotated[float, Field(ge=0.2, le=1.0)] = 0.3
    max_swing: Annotated[float, Field(ge=0.2, le=1.0)] = 1.0
    min_double_support: Annotated[float, Field(ge=0.1, le=0.5)] = 0.1
    speed_up_only: bool = False
    crossover: bool = False
    crossover_clearance: Annotated[float, Field(ge=0.01, le=0.1)] = 0.03
    max_crossing: Annotated[float, Field(ge=0.0, le=0.2)] = 0.12
    step_region: Literal["paper", "kinematic"] = "paper"
    capture_steps: Annotated[int, Field(ge=1, le=2)] = 1

    @model_validator(mode="after")
    def _check_swing(self) -> Self:
        if self.min_swing > self.max_swing:
            raise ValueError(f"@min_swing: must be at most max_swing = {self.max_swing:g} "
                             f"(got {self.min_swing:g})")
        return self


class Push(_Frozen):
    """An external force applied at a body's CoM, half-sine (the default) or constant.

    When: ``t``, or ``step`` and ``at`` in gait terms: a fraction of that step's swing
    (``in = "single_support"``, the default) or of its double support. How hard: two of
    ``impulse``, ``peak_force`` and ``duration`` (default 0.05 s), with ``impulse = 2 *
    peak_force * duration / pi`` for a half sine and ``peak_force * duration`` for a
    constant force; or ``dv``, a change of velocity, whose impulse is ``dv`` times the
    robot's mass (85 kg; a payload is not counted). Which clock: the gait's (the default:
    the nominal schedule, ``t`` fixed before the run), or the robot's (``clock = "robot"``,
    with ``step`` and ``at``): the push starts ``at`` times the gait's nominal phase
    duration after the robot's walker begins that step's phase, wherever re-timed steps
    have moved it, as IHMC's push tests start a push a delay after the swing foot lifts.
    Which way: ``direction`` in the world
    frame, or in the gait's nominal heading at the push (``frame = "heading"``,
    :meth:`Gait.heading_at`). Impulse and peak force together describe a stiff, short push
    like the paper's rigid bar.

    The scenario resolves the gait terms when it validates: its pushes then have ``t``,
    ``impulse`` and a world ``direction``, and keep ``step``, ``at`` and ``dv`` as given
    (checked against ``t`` and ``impulse`` if the scenario validates again).

    Attributes:
        t: Start of the force profile [s] (or give ``step`` and ``at``).
        step: The step of the gait clock the push is in (with ``at``; instead of ``t``).
        at: Where in that step's phase it starts, 0 (its start) to 1 (its end).
        phase: The phase of the step ``at`` is a fraction of (unset: single support); the
            TOML key is ``in``.
        impulse: Integral of the force [N·s].
        dv: Change of velocity [m/s] (instead of ``impulse``): impulse / robot's mass.
        peak_force: Peak of the profile [N].
        duration: Length of the profile [s].
        profile: "half_sine", or "constant" (a step up and down, as IHMC's tests push).
        direction: Direction, normalised by the loader.
        frame: "world", or "heading": ``direction`` is in the robot's nominal heading.
        body: Robot body the force acts on.
        clock: "gait" (``t`` from the nominal schedule), or "robot": from the start of
            the step's phase as the robot's walker runs it
            (:class:`pushsim.sim.plants.pushes.PushClock`); ``t`` is
            then the gait clock's time until the run, and the push's start as run after it.
    """

    model_config = ConfigDict(**_Frozen.model_config, populate_by_name=True)

    t: Annotated[float, Field(ge=0.0)] | None = None
    step: Annotated[int, Field(ge=0, le=bounds.MAX_STEP_INDEX)] | None = None
    at: Annotated[float, Field(ge=0.0, le=1.0)] | None = None
    phase: PushPhase | None = Field(default=None, alias="in")
    impulse: Annotated[float, Field(gt=0.0, le=bounds.MAX_IMPULSE)] | None = None
    dv: Annotated[float, Field(gt=0.0, le=bounds.MAX_DV)] | None = None
    peak_force: Annotated[float, Field(gt=0.0, le=bounds.MAX_PEAK_FORCE)] | None = None
    duration: Annotated[float, Field(ge=bounds.PUSH_DURATION[0],
                                     le=bounds.PUSH_DURATION[1])] = 0.05
    profile: Profile = "half_sine"
    direction: Vec3 = (1.0, 0.0, 0.0)
    frame: Literal["world", "heading"] = "world"
    body: str = "torso"
    clock: Literal["gait", "robot"] = "gait"

    @field_validator("direction")
    @classmethod
    def _normalise(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        n = math.sqrt(sum(c * c for c in v))
        if math.isinf(n) and all(math.isfinite(c) for c in v):  # squares past 1e308
            n = math.hypot(*v)
        if not n > 1e-9 or not math.isfinite(n):
            raise ValueError(f"must be a non-zero, finite vector (got {list(v)})")
        if abs(n - 1.0) <= 4.0 * sys.float_info.epsilon:
            # unit already, to rounding: kept as it is, so that a scenario validated again
            # (check_scenario, replace, pushsim.run of a Scenario) keeps its bits; dividing
            # by 0.9999999999999999 moved them in the last place
            return v
        return (v[0] / n, v[1] / n, v[2] / n)

    @field_validator("body")
    @classmethod
    def _known_body(cls, v: str) -> str:
        bodies = _BODIES.get()
        if bodies is not None and v not in bodies:
            raise ValueError(f"unknown body {v!r}; the robot has: {', '.join(sorted(bodies))}")
        return v

    @model_validator(mode="before")
    @classmethod
    def _when_and_how_hard(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        given = {k for k, v in data.items() if v is not None}
        if "t" not in given and "step" not in given:
            raise ValueError("give t [s], or step and at (got neither)")
        if "step" in given and "at" not in given:
            raise ValueError("give at (0 to 1) with step")
        if data.get("clock") == "robot" and "step" not in given:
            raise ValueError('clock = "robot": give step and at (the robot\'s own phase of '
                             "that step starts the push)")
        for key in ("at", "in", "phase"):
            if key in given and "step" not in given:
                raise ValueError(f"{key}: only with step (a push given by t is placed by t)")
        if not given & {"impulse", "peak_force", "dv"}:
            raise ValueError("give impulse [N*s], dv [m/s] or peak_force [N] (got none)")
        if "dv" in given and "peak_force" in given:
            raise ValueError("give dv with duration (default 0.05 s), not with peak_force")
        if "impulse" in given and "peak_force" in given:  # a rigid-bar push: as long as needed
            if "duration" in given:
                raise ValueError("give two of impulse [N*s], peak_force [N] and duration [s],"
                                 " not all three")
            j, f = data["impulse"], data["peak_force"]
            if isinstance(j, int | float) and isinstance(f, int | float) and j > 0 and f > 0:
                data = {k: v for k, v in data.items() if k != "peak_force"}
                data["duration"] = (j / f if data.get("profile") == "constant"
                                    else j * math.pi / (2.0 * f))
        return data

    @model_validator(mode="after")
    def _peak_bounded(self) -> Self:
        if self.impulse is None and self.peak_force is None:
            return self  # a dv push: bounded when its scenario resolves it
        if self.peak > bounds.MAX_PEAK_FORCE:
            raise ValueError(f"@duration: {self.magnitude:g} N*s in {self.duration:g} s peaks at "
                             f"{_newtons(self.peak)} N; at most {bounds.MAX_PEAK_FORCE:g} N "
                             "(sim/config/bounds.py)")
        return self

    @property
    def magnitude(self) -> float:
        """Impulse [N·s] whichever way the push was given."""
        if self.impulse is not None:
            return self.impulse
        if self.peak_force is None:
            raise ValueError("a dv push's impulse is its scenario's (dv times the robot's "
                             "mass): read the push from a validated scenario")
        if self.profile == "constant":
            return self.peak_force * self.duration
        return 2.0 * self.peak_force * self.duration / math.pi

    @property
    def peak(self) -> float:
        """Peak force [N] of the profile."""
        if self.profile == "constant":
            return self.magnitude / self.duration
        return self.magnitude * math.pi / (2.0 * self.duration)

    def force(self, t: float) -> tuple[float, float, float]:
        """World-frame force [N] at time ``t``.

        The constant profile acts on ``[t, t + duration)``, its ends taken 1 ns early so
        that a physics or control step's grid samples it ``duration / step`` times
        wherever it starts, and a push of 50 ms gives 50 physics steps' impulse exactly.
        """
        if self.profile == "constant":
            s = t - self.start
            f = self.peak if -1e-9 <= s < self.duration - 1e-9 else 0.0
        else:
            u = (t - self.start) / self.duration
            f = self.peak * math.sin(math.pi * u) if 0.0 <= u <= 1.0 else 0.0
        return (f * self.direction[0], f * self.direction[1], f * self.direction[2])

    @property
    def start(self) -> float:
        """``t`` [s], which a push given by step and at has once its scenario resolved it."""
        if self.t is None:
            raise ValueError("a push given by step and at has its time from its scenario's "
                             "gait: read the push from a validated scenario")
        return self.t


def _newtons(f: float) -> str:
    """A force for a message: whole newtons, or three digits past a million (1e300 too)."""
    return f"{f:.0f}" if abs(f) < 1e6 else f"{f:.3g}"


class Payload(_Frozen):
    """A load carried on the torso, unknown to the controller (a 0.2 m box of uniform density).

    Attributes:
        mass: [kg], up to 40 (half the robot's mass).
        position: Its centre [m] in the torso's body frame, each coordinate within 0.5 m.
    """

    mass: Annotated[float, Field(gt=0.0, le=40.0)]
    position: Annotated[tuple[Annotated[float, Field(ge=-0.5, le=0.5)], ...],
                        BeforeValidator(_vec3)] = (0.0, 0.0, 0.0)


class RobotSettings(_Frozen):
    """``[robot]``: the robot the controller faces (``pushsim.sim.robot.realism``).

    Fields left out take the preset's values.

    Attributes:
        preset: "ideal" (ideal sensors, no delay, the controller's model the simulator's)
            or "realistic" (values of typical humanoid hardware, ``pushsim.sim.robot.realism``).
        latency: Sensing to actuation [s], whole control ticks (0.002 s), at most 0.05.
        payload: A load on the torso the controller does not know of.
        mass_error: Relative error of the controller's link masses, drawn per link
            from the scenario's seed, uniform within +-mass_error (at most 0.3).
    """

    preset: Preset = "ideal"
    latency: Annotated[float, Field(ge=0.0, le=0.05)] | None = None
    payload: Payload | None = None
    mass_error: Annotated[float, Field(ge=0.0, le=0.3)] | None = None

    @field_validator("latency")
    @classmethod
    def _whole_ticks(cls, v: float | None) -> float | None:
        if v is not None and abs(v / CONTROL_TICK - round(v / CONTROL_TICK)) > 1e-6:
            raise ValueError(f"must be a whole number of control ticks of {CONTROL_TICK:g} s "
                             f"(got {v:g})")
        return v


class SensorSettings(_Frozen):
    """``[sensors]``: 1-sigma noise of each sensor (None: the robot preset's value).

    Attributes:
        imu_attitude_noise: [rad] about each axis, and a constant bias of the same size
            (drawn once per run); at most 0.1.
        gyro_noise: [rad/s], at most 1.
        ft_force_noise: [N] per axis of each ankle F/T sensor, at most 50.
        ft_torque_noise: [N·m] per axis, at most 5.
        encoder_noise: [rad] per joint, at most 0.01.
    """

    imu_attitude_noise: Annotated[float, Field(ge=0.0, le=0.1)] | None = None
    gyro_noise: Annotated[float, Field(ge=0.0, le=1.0)] | None = None
    ft_force_noise: Annotated[float, Field(ge=0.0, le=50.0)] | None = None
    ft_torque_noise: Annotated[float, Field(ge=0.0, le=5.0)] | None = None
    encoder_noise: Annotated[float, Field(ge=0.0, le=0.01)] | None = None


class WorldSettings(_Frozen):
    """``[world]``: the floor.

    Attributes:
        friction: Sliding friction coefficient between the soles and the floor, 0.1-2.
    """

    friction: Annotated[float, Field(ge=0.1, le=2.0)] = 1.0


# ``[controller]`` and ``[controller.hip]``: built from pushsim.sim.config.controller.PARAMS
ControllerSettings, HipSettings = settings_models(_Frozen, __name__)

Outcome = Literal["survived", "fell"]
_Outcomes = Annotated[tuple[Outcome, ...], BeforeValidator(_list_to_tuple)] | None


class Ablation(_Frozen):
    """Per push, run alone: whether each strategy survives it (``pushsim ablate``).

    Attributes:
        stabilizer: The stabilizer alone, no re-planning (pushsim.sim.config.strategy).
        zmp: ZMP re-planning, footstep optimization off.
        full: The paper's simultaneous ZMP/footstep optimization.
        timing: ``hip`` plus step timing (beyond the paper).
        timing_crossover: ``timing`` plus crossover steps; the TOML key is
            ``"timing+crossover"``, the strategy's name.
        hip: ``full`` plus the upper body's angular momentum (beyond the paper).
        reach: ``full`` in the step region from the robot's legs (beyond the paper).
        fast: ``timing`` with swings down to 0.2 s (beyond the paper).
        all: every layer beyond the paper (``timing+crossover``, the legs' region, 0.2 s
            swings).
        capture: ``all`` with multi-step capture (beyond the paper).
    """

    stabilizer: _Outcomes = None
    zmp: _Outcomes = None
    full: _Outcomes = None
    timing: _Outcomes = None
    timing_crossover: _Outcomes = Field(None, alias="timing+crossover")
    hip: _Outcomes = None
    reach: _Outcomes = None
    fast: _Outcomes = None
    all: _Outcomes = None
    capture: _Outcomes = None

    def outcomes(self, strategy: str) -> tuple[str, ...] | None:
        """The expected outcomes of a strategy by its name (None: not given)."""
        return getattr(self, strategy.replace("+", "_"))


class Expect(_Frozen):
    """What a run must show to pass (exit 0); each entry optional.

    Attributes:
        fall: Whether the robot must (True) or must not (False) fall.
        responses: Per push, in order: "none", "zmp" or "footstep".
        ablation: Per strategy and push, "survived" or "fell" (``pushsim ablate``).
    """

    fall: bool | None = None
    responses: Annotated[tuple[Response, ...], BeforeValidator(_list_to_tuple)] | None = None
    ablation: Ablation | None = None


class Scenario(_Frozen):
    """A validated scenario: what to run, how to walk, which pushes, what must hold.

    Attributes:
        name: The scenario's name, ``[a-z0-9_-]+``; its run folder is ``runs/<name>/``.
        description: Free text, shown by ``pushsim scenarios``.
        model: The plant it is written for: "mujoco" (the whole-body robot) or "lip"
            (the paper's two-LIP error model); ``--model`` overrides it.
        duration: Simulated time [s].
        seed: Seed of every random draw (sensor noise, mass errors).
        gait: ``[gait]``: step timing and walking commands.
        planner: ``[planner]``: the ZMP/footstep QP's options.
        push: ``[[push]]``: the pushes.
        expect: ``[expect]``: what the run must show to exit 0.
        robot: ``[robot]``: the robot the controller faces (realism).
        sensors: ``[sensors]``: sensor noise.
        world: ``[world]``: the floor.
        controller: ``[controller]``: the whole-body controller's constants
            (``pushsim params``; :mod:`pushsim.sim.config.controller`).
    """

    name: Annotated[str, Field(pattern=r"^[a-z0-9_-]+$", max_length=bounds.MAX_NAME)]
    description: str = ""
    model: Model = "mujoco"
    duration: Annotated[float, Field(ge=bounds.MIN_DURATION, le=bounds.MAX_DURATION)]
    seed: Annotated[int, Field(ge=0, lt=2**63)] = 0
    gait: Gait = Gait()
    planner: PlannerOptions = PlannerOptions()
    push: Annotated[tuple[Push, ...], BeforeValidator(_list_to_tuple)] = ()
    expect: Expect = Expect()
    robot: RobotSettings = RobotSettings()
    sensors: SensorSettings = SensorSettings()
    world: WorldSettings = WorldSettings()
    controller: ControllerSettings = ControllerSettings()  # type: ignore[valid-type]

    @model_validator(mode="after")
    def _check(self) -> Self:
        object.__setattr__(self, "push", tuple(self._resolved(i, p)
                                               for i, p in enumerate(self.push)))
        if len(self.push) > bounds.MAX_PUSHES:
            raise ValueError(f"@push: at most {bounds.MAX_PUSHES} pushes, each forks a shadow "
                             f"of the run (sim/config/bounds.py; got {len(self.push)})")
        for i, p in enumerate(self.push):
            if p.start + p.duration > self.duration:
                raise ValueError(
                    f"@push[{i}].{'t' if p.step is None else 'step'}: the push must end within "
                    f"the run: it ends at {p.start + p.duration:g} s, duration = "
                    f"{self.duration:g} s"
                )
        g = self.gait
        if g.steps is not None and g.step_start(g.steps) > self.duration + 1e-9:
            raise ValueError(
                f"@gait.steps: {g.steps} steps end at {g.step_start(g.steps):g} s, after the "
                f"run (duration = {self.duration:g} s)"
            )
        if self.expect.responses is not None and len(self.expect.responses) != len(self.push):
            raise ValueError(
                f"@expect.responses: needs one entry per push ({len(self.push)}), "
                f"got {len(self.expect.responses)}"
            )
        ablation = self.expect.ablation
        for name in ("stabilizer", "zmp", "full", "hip", "timing", "timing+crossover"):
            got = None if ablation is None else ablation.outcomes(name)
            if got is not None and len(got) != len(self.push):
                raise ValueError(
                    f"@expect.ablation.{name}: needs one entry per push ({len(self.push)}), "
                    f"got {len(got)}"
                )
        return self

    def _resolved(self, i: int, p: Push) -> Push:
        """Push ``i`` with its gait terms resolved: ``t``, ``impulse``, a world direction.

        Idempotent: a resolved push keeps ``step``, ``at`` and ``dv``, and validated again
        they must give the ``t`` and ``impulse`` it has (else the gait or the push was
        changed under it, and which one holds is not guessed).
        """
        update: dict[str, Any] = {}
        if p.step is not None:
            assert p.at is not None  # Push's own validator
            t = self.gait.time_in(p.step, p.at, p.phase or "single_support")
            if p.clock == "robot" and p.t is not None:
                t = p.t  # its start as run (a run's scenario.json), the robot's phase's
            if p.t is not None and abs(p.t - t) > 1e-9:
                raise ValueError(f"@push[{i}].t: {p.t:.6g} s is not step {p.step} at {p.at:g} "
                                 f"of its {(p.phase or 'single_support').replace('_', ' ')} "
                                 f"({t:.6g} s); give t, or "
                                 "step and at")
            update["t"] = t
        if p.dv is not None:
            from pushsim.sim.robot.model import MASS

            j = p.dv * MASS
            if p.impulse is not None and abs(p.impulse - j) > 1e-9 * j:
                raise ValueError(f"@push[{i}].impulse: {p.impulse:.6g} N*s is not dv = {p.dv:g} "
                                 f"m/s times the robot's {MASS:g} kg; give impulse or dv")
            update["impulse"] = j
        if p.frame == "heading":
            yaw = self.gait.heading_at(update["t"] if "t" in update else p.start)
            c, s_, (x, y, z) = math.cos(yaw), math.sin(yaw), p.direction
            update["direction"] = (c * x - s_ * y, s_ * x + c * y, z)
            update["frame"] = "world"
        if not update:
            return p
        out = p.model_copy(update=update)
        if out.peak > bounds.MAX_PEAK_FORCE:
            raise ValueError(f"@push[{i}].dv: {out.magnitude:.3g} N*s in {out.duration:g} s "
                             f"peaks at {_newtons(out.peak)} N; at most "
                             f"{bounds.MAX_PEAK_FORCE:g} N (sim/config/bounds.py)")
        return out

    def replace(self, **fields: Any) -> Scenario:
        """A copy with ``fields`` replaced, validated like a file (``source``: its name).

        Nested tables may be given as dicts or as their classes, e.g.
        ``replace(duration=8.0, gait={"steps": 8})``.

        Raises:
            ScenarioError: The result is not a valid scenario.
        """
        data = self.model_dump(by_alias=True)
        data.update({k: v.model_dump(by_alias=True) if isinstance(v, BaseModel) else v
                     for k, v in fields.items()})
        return parse_scenario(data, f"{self.name} (replace)")

    def with_push(self, response: Response | None = None, **push: Any) -> Scenario:
        """A copy with one more push, e.g. ``with_push(t=12.0, impulse=20.0)`` (:class:`Push`).

        Args:
            response: Its expected response, appended to ``[expect] responses`` when the
                scenario has them (then it is required: one entry per push).
            **push: The push's fields.

        Raises:
            ScenarioError: An invalid push, or a push the scenario's expectations miss.
        """
        data = self.model_dump(by_alias=True)
        data["push"] = [*data["push"], push]
        source = f"{self.name} (with_push)"
        responses = data["expect"]["responses"]
        if responses is not None:  # None as the new entry: refused, naming the field
            data["expect"]["responses"] = [*responses, response]
        elif response is not None:
            raise ScenarioError([f"{source}: response: the scenario expects no responses "
                                 "for its other pushes"])
        return parse_scenario(data, source)


class ScenarioError(ValueError):
    """A scenario file that cannot be used; ``messages`` has one line per problem."""

    def __init__(self, messages: list[str]):
        super().__init__("\n".join(messages))
        self.messages = messages


def _loc(loc: Iterable[int | str]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif not part.startswith("function-") and part not in ("tagged-union",):
            out += f".{part}" if out else part
    return out


def _message(err: Mapping[str, Any]) -> str:
    msg = str(err["msg"]).removeprefix("Value error, ")
    msg = msg.replace("Input should be greater than or equal to", "must be >=")
    msg = msg.replace("Input should be less than or equal to", "must be <=")
    msg = msg.replace("Input should be greater than", "must be >")
    msg = msg.replace("Input should be less than", "must be <")
    msg = msg.replace("Input should be a finite number", "must be finite")
    msg = msg.replace("Input should be", "must be")
    msg = msg.replace("String should match pattern", "must match")
    if err["type"] == "extra_forbidden":
        msg = "unknown key"
    if err["type"] == "missing":
        return "required field is missing"
    if err["type"] not in ("value_error", "assertion_error") and "input" in err:
        got = repr(err["input"])
        msg += f" (got {got if len(got) <= 60 else got[:50] + '...' + got[-6:]})"
    return msg


def parse_scenario(data: dict[str, Any], source: str,
                   bodies: Iterable[str] | None = None) -> Scenario:
    """Validate already-parsed TOML data.

    Args:
        data: The TOML document as a dict.
        source: File name used in error messages.
        bodies: Body names a push may name; None skips that check.

    Returns:
        The frozen scenario.

    Raises:
        ScenarioError: One message per problem, each naming ``source`` and the field.
    """
    token = _VALIDATING.set(True)
    known = _BODIES.set(frozenset(bodies) if bodies is not None else None)
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(_lines(exc, source)) from None
    finally:
        _BODIES.reset(known)
        _VALIDATING.reset(token)


def _lines(exc: ValidationError, source: str) -> list[str]:
    """One ``source: field: problem`` line per validation error."""
    lines = []
    for err in exc.errors():
        where, msg = _loc(err["loc"]), _message(err)
        if msg.startswith("@"):  # a cross-field check naming its own field
            field, msg = msg[1:].split(": ", 1)
            where = f"{where}.{field}" if where else field
        lines.append(f"{source}: {where or '(top level)'}: {msg}")
    return lines


def scenario_path(source: str | os.PathLike) -> Path:
    """The file a scenario argument names: a path, or a built-in scenario's name.

    An existing file wins; otherwise a bare name (no ``.toml``, no folder) is looked up
    among the built-in scenarios (:func:`pushsim.sim.config.resources.builtin_scenarios`).

    Raises:
        ScenarioError: Neither an existing file nor a built-in name.
    """
    path = Path(source)
    if path.is_file():
        return path
    text = str(source)
    builtin = builtin_scenarios()
    if path.suffix == "" and "/" not in text and "\\" not in text:
        if text in builtin:
            return builtin[text]
        raise ScenarioError([f"{text}: no such file, nor a built-in scenario (built-in: "
                             f"{', '.join(builtin)}; `pushsim scenarios` lists them)"])
    return path  # a missing file: load_scenario says so


def load_scenario(source: str | os.PathLike, bodies: Iterable[str] | None = None
                  ) -> Scenario:
    """Read and validate a scenario: a TOML file, or a built-in scenario by name.

    Args:
        source: A path, or a built-in name such as ``"paper_fig7"`` (:func:`scenario_path`).
        bodies: Body names a push may name (by default the robot's bodies).

    Raises:
        ScenarioError: Unknown name, unreadable file, TOML syntax error or invalid content.
    """
    path = scenario_path(source)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError([f"{path}: cannot read file: {exc.strerror or exc}"]) from None
    except UnicodeDecodeError as exc:  # latin-1, UTF-16, binary: say where
        raise ScenarioError([f"{path}: not UTF-8 (byte 0x{exc.object[exc.start]:02x} at "
                             f"offset {exc.start})"]) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([f"{path}: TOML syntax error: {exc}"]) from None
    if bodies is None:
        bodies = _robot_bodies()
    return parse_scenario(data, str(path), bodies)


def _robot_bodies() -> frozenset[str]:
    from pushsim.sim.robot.model import robot_body_names  # imports mujoco; only when needed

    return robot_body_names()


def check_scenario(scenario: Scenario, source: str = "scenario") -> Scenario:
    """Validate a scenario built in code exactly as a TOML file is validated.

    Construction already checks every field; this adds what needs the robot (a push's
    ``body`` must be one of its bodies) and returns the scenario.

    Raises:
        ScenarioError: One message per problem, each naming ``source`` and the field.
    """
    data = scenario.model_dump(mode="python", exclude_unset=False, by_alias=True)
    return parse_scenario(data, source, _robot_bodies())
