"""The whole-body controller's constants: their values, units, meanings and bounds.

:class:`WholeBodyParams` is what :class:`pushsim.sim.robot.controller.Controller` runs
with. Every field can be set from a scenario's ``[controller]`` table, validated against
the bound :data:`PARAMS` gives (with its reason) like every scenario field, and
``pushsim params`` lists them all. A run's ``summary.json`` records the constants in
force (``controller``), and a map's cell cache key includes them.

Fields that may be switched off (``alpha``, ``force_damping``, ``fallback_margin``,
``level_time``) take a string there: ``"scheduled"`` or ``"off"``. The hip strategy's
constants are the sub-table ``[controller.hip]``; they act when the strategy turns the
hip strategy on (``hip``, ``timing``, ``timing+crossover``).

How each default was chosen, with the maps measured before and after, is in the docs'
lab notebook.
"""

from __future__ import annotations

from typing import Annotated, Any, NamedTuple

from pydantic import Field, create_model

from pushsim.planner.support import Sole
from pushsim.stabilizer.hip import HipParams

# the sole is 0.22 x 0.12 m: a margin of 5 cm leaves 2 cm of it across, the least a ZMP
# plan and a CoP target can be placed in
_MARGIN = (0.0, 0.05, "a margin of 5 cm leaves 2 cm of the 0.12 m sole across")
_GAIN = (0.0, 2.0, "1 is the physics; past 2 the term is more than twice what it models")
_FILTER = (0.0, 0.2, "a low-pass slower than 0.2 s lags a push past the step that must "
           "answer it")
_POLE = (1e-3, 50.0, "a stable pole (> 0), at most 50 /s (20 ms, ten control ticks): "
         "faster is past what the position servos follow")


class Param(NamedTuple):
    """One constant's documentation and bound (inclusive) for ``[controller]``."""

    unit: str
    meaning: str
    low: float | None = None  # None: a bool or a sub-table
    high: float | None = None
    reason: str = ""
    off: str | None = None  # the string that means None in a scenario ("off", "scheduled")


PARAMS: dict[str, Param] = {
    "plan_margin": Param(
        "m", "the planner plans the ZMP inside the soles shrunk by this, leaving the "
        "stabilizer room", *_MARGIN),
    "stab_margin": Param(
        "m", "the modified ZMP (36) is saturated to the soles shrunk by this", *_MARGIN),
    "fallback_margin": Param(
        "m", "the soles' margin of the planner's fallback plan when none fits plan_margin "
        "(status full_sole)", *_MARGIN, off="off"),
    "alpha": Param(
        "1/s", "a fixed second pole of the stabilizer (36); \"scheduled\": omega, rising "
        "before each touch-down (handover_pole)", *_POLE, off="scheduled"),
    "alpha_max": Param("1/s", "the fastest scheduled pole", *_POLE),
    "handover": Param(
        "1/omega", "time constants before a touch-down at which the scheduled pole starts "
        "to rise", 0.0, 5.0, "five time constants (1.5 s) are longer than any step"),
    "damping": Param(
        "N·m·s/rad", "ankle damping D: a loaded foot tilts at (CoP torque error) / D",
        10.0, 2000.0, "at 10 a 1 mm CoP error tilts the foot 4.7 deg/s; at 2000 a 1 cm "
        "error 0.24 deg/s, too slow to matter within a step"),
    "velocity_filter": Param(
        "s", "time constant of the CoM-velocity estimate's low-pass", *_FILTER),
    "force_damping": Param(
        "N·s/m", "foot force difference D in double support: feet moved apart at (load "
        "error) / D", 100.0, 1e5, "at 100 a 10 N error moves the feet 0.1 m/s; at 1e5 "
        "a whole 833 N transfer error moves them 1 mm in 0.12 s, half a double support",
        off="off"),
    "swing_level": Param(
        "-", "the swing foot's target turned against the measured lean, so that it lands "
        "flat where planned"),
    "momentum": Param(
        "-", "gain of the IK reference's angular momentum in the desired model and the "
        "planner's DCM", *_GAIN),
    "momentum_filter": Param("s", "time constant of that angular momentum's low-pass",
                             *_FILTER),
    "ground_seek": Param(
        "m/s", "speed at which a landed foot that carries nothing is lowered until it "
        "does (0: off)", 0.0, 1.0, "at 1 m/s the 3 cm deepest is reached in 30 ms, as "
        "fast as a landing"),
    "level_time": Param(
        "s", "time constant over which the IMU's tilt error is learnt from the loaded "
        "soles", 0.01, 60.0, "a time constant of five control ticks at least; past a "
        "minute nothing is learnt within a run", off="off"),
    "push_momentum": Param(
        "-", "gain on a push's measured angular momentum as CoM velocity for the "
        "stabilizer", *_GAIN),
    "push_deadband": Param(
        "N·m·s", "per axis, the measured angular momentum beyond the reference's left "
        "out of push_momentum", 0.0, 20.0, "20 N·m·s is a 70 N·s push at the torso's "
        "0.29 m, more than any survived push gives"),
    "yaw_momentum": Param(
        "-", "cost of the IK reference's centroidal yaw momentum against the unit-weight "
        "tasks", 0.0, 100.0, "past 100 it overrules the feet's and the CoM's tasks"),
    "com_height_cost": Param(
        "1/m", "cost of the IK's CoM-height task, against the soles' position cost of 200 "
        "and the CoM's horizontal 100 (all and capture: 1000, the height before the swing "
        "sole)", 1.0, 1.0e4, "below 1 the posture task holds the height; past 1e4 the "
        "height overrules every other task fifty times over"),
    "hip": Param(
        "-", "the hip strategy's constants, [controller.hip] (pushsim.stabilizer.hip): "
        "inertia [kg·m²], deadband [N·m·s], follow [s], release [s], max_angle [rad], "
        "axes"),
}

HIP_PARAMS: dict[str, Param] = {
    "inertia": Param("kg·m²", "reference angular momentum per unit trunk rate, roll "
                     "and pitch", 0.1, 50.0, "the whole robot's about its CoM is about 15"),
    "deadband": Param("N·m·s", "excess momentum left to the ground", 0.0, 20.0,
                      "as push_deadband"),
    "follow": Param("s", "how fast the stored momentum follows the excess", 0.002, 1.0,
                    "one control tick at least; a second is slower than a push"),
    "release": Param("s", "how fast it is let go, and the trunk returns upright", 0.01, 10.0,
                     "five control ticks at least; past 10 s the trunk never returns"),
    "max_angle": Param("rad", "the trunk's turn from upright, roll and pitch", 0.0, 0.5,
                       "the torso's pitch and the hips' roll ranges"),
    "axes": Param("-", "which turns store momentum: roll, pitch"),
}


class WholeBodyParams(NamedTuple):
    """The whole-body controller's constants (:data:`PARAMS` says what each is, in units).

    Attributes:
        plan_margin: [m] the planner's soles' margin.
        stab_margin: [m] the stabilizer's soles' margin.
        alpha: [1/s] a fixed second pole of (36); None: scheduled by the time to the next
            touch-down (:func:`pushsim.stabilizer.laws.handover_pole`), up to ``alpha_max``.
        alpha_max: [1/s] the fastest scheduled pole.
        handover: [1/omega] time constants before the touch-down the pole starts to rise.
        damping: [N·m·s/rad] ankle damping of :class:`pushsim.stabilizer.FootCompliance`.
        velocity_filter: [s] the CoM-velocity estimate's low-pass.
        force_damping: [N·s/m] D of :class:`pushsim.stabilizer.ForceDifference`; None: off.
        swing_level: The swing foot levelled against the lean (:mod:`pushsim.stabilizer.level`).
        momentum: [-] gain of :class:`pushsim.stabilizer.momentum.MomentumFeed`.
        momentum_filter: [s] its low-pass.
        ground_seek: [m/s] :class:`pushsim.stabilizer.ground.GroundSeek`'s speed; 0: off.
        fallback_margin: [m] the planner's fallback soles' margin; None: no fallback.
        hip: The hip strategy's constants; None: the trunk is held upright (the strategy
            sets it, :func:`pushsim.sim.config.strategy.upper_body`).
        level_time: [s] the IMU tilt error's learning time constant; None: not learnt.
        push_momentum: [-] gain of :func:`pushsim.stabilizer.momentum.push_velocity`.
        push_deadband: [N·m·s] its deadband.
        yaw_momentum: [-] the IK's yaw-momentum cost (:class:`pushsim.sim.robot.ik.WholeBodyIK`).
        com_height_cost: [-] the IK's CoM-height cost; the strategies ``all`` and
            ``capture`` default it to
            :data:`pushsim.sim.config.strategy.HELD_HEIGHT_COST`.
    """

    plan_margin: float = 0.03
    stab_margin: float = 0.005
    alpha: float | None = None
    alpha_max: float = 8.0
    handover: float = 1.0
    damping: float = 150.0
    velocity_filter: float = 0.02
    force_damping: float | None = 5.0e3
    swing_level: bool = True
    momentum: float = 1.0
    momentum_filter: float = 0.01
    ground_seek: float = 0.1
    fallback_margin: float | None = 0.005
    hip: HipParams | None = None
    level_time: float | None = 1.0
    push_momentum: float = 1.0
    push_deadband: float = 1.5
    yaw_momentum: float = 3.0
    com_height_cost: float = 20.0

    def soles(self) -> tuple[Sole, Sole | None, Sole]:
        """The soles the margins make: planned in, the planner's fallback, stabilized in."""
        fallback = None if self.fallback_margin is None else Sole(margin=self.fallback_margin)
        return Sole(margin=self.plan_margin), fallback, Sole(margin=self.stab_margin)


def _field(p: Param, default_type: type) -> Any:
    """The pydantic type of one ``[controller]`` entry: bounded, or its ``off`` string."""
    if p.low is None:
        return default_type | None, None
    bounded = Annotated[float, Field(ge=p.low, le=p.high)]
    if p.off is not None:
        from typing import Literal

        return bounded | Literal[p.off] | None, None  # type: ignore[valid-type]
    return bounded | None, None


def _hip_field(name: str, p: Param) -> Any:
    if name == "axes":
        return tuple[bool, bool] | None, None
    bounded = Annotated[float, Field(ge=p.low, le=p.high)]
    if name == "inertia":
        return tuple[bounded, bounded] | None, None  # type: ignore[valid-type]
    return bounded | None, None


def settings_models(base: type, module: str) -> tuple[type, type]:
    """The pydantic models of ``[controller]`` and ``[controller.hip]`` on ``base``.

    ``module``: the module that binds them to the names ``ControllerSettings`` and
    ``HipSettings`` (so that they pickle, for map workers and shadows).

    Every entry optional (None: the default in :class:`WholeBodyParams` or
    :class:`pushsim.stabilizer.hip.HipParams`); built from :data:`PARAMS` so that the
    table, the bounds and ``pushsim params`` cannot drift apart.
    """
    hip: Any = create_model("HipSettings", __base__=base, __module__=module,
                       __doc__="``[controller.hip]``: the hip strategy's constants.",
                       **{k: _hip_field(k, p) for k, p in HIP_PARAMS.items()})
    fields: dict[str, Any] = {}
    for name, p in PARAMS.items():
        if name == "hip":
            fields[name] = (hip | None, None)
        elif name == "swing_level":
            fields[name] = (bool | None, None)
        else:
            fields[name] = _field(p, float)
    ctl: Any = create_model("ControllerSettings", __base__=base, __module__=module,
                       __doc__="``[controller]``: the whole-body controller's constants "
                       "(``pushsim params``); each optional.", **fields)
    return ctl, hip


def params_of(settings: Any, hip_on: bool, layers: dict[str, Any] | None = None
              ) -> WholeBodyParams:
    """The constants in force: the defaults with a scenario's ``[controller]`` entries.

    ``hip_on``: whether the strategy turns the hip strategy on (then ``hip`` is
    :class:`~pushsim.stabilizer.hip.HipParams` with ``[controller.hip]``'s entries; else
    None). ``layers``: the strategy's own defaults
    (:func:`pushsim.sim.config.strategy.controller_layers`), which the scenario's entries
    override.
    """
    given: dict[str, Any] = {} if settings is None else {
        k: v for k, v in settings if v is not None and k != "hip"}
    for name, value in list(given.items()):
        if PARAMS[name].off is not None and value == PARAMS[name].off:
            given[name] = None
        elif isinstance(value, int) and not isinstance(value, bool):
            given[name] = float(value)
    hip = None
    if hip_on:
        hip_given = {} if settings is None or settings.hip is None else {
            k: v for k, v in settings.hip if v is not None}
        hip = HipParams()._replace(**hip_given)
    return WholeBodyParams()._replace(**(layers or {}))._replace(**given, hip=hip)


def as_dict(params: WholeBodyParams) -> dict[str, Any]:
    """The constants as JSON values (summary.json's ``controller``; the maps' cache key)."""
    out = params._asdict()
    out["hip"] = None if params.hip is None else {
        k: list(v) if isinstance(v, tuple) else v for k, v in params.hip._asdict().items()}
    return out
