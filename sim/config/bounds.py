"""The physical bounds of every scenario input, in one place, with the reason for each.

``pushsim.sim.config.scenario`` validates against these, for TOML files and for scenarios built
in code alike. A value outside them is refused before anything runs: a
scenario that passes ``pushsim check`` runs to a verdict.

Every float of a scenario must also be finite: NaN and infinity are refused everywhere.
"""

from __future__ import annotations

import math

PHYSICS_STEP = 0.001  # [s] MuJoCo's timestep (models/e2dr: <option timestep="0.001">)
CONTROL_TICK = 0.002  # [s] the whole-body controller's tick (500 Hz; sim.wholebody)

# [s] an hour of simulated time: a soak is minutes; an hour of the whole body is hours of
# wall time here, and a run's records grow with it (a 1e12 s run asked numpy for 7 PiB)
MAX_DURATION = 3600.0
MIN_DURATION = CONTROL_TICK  # [s] a shorter run simulates nothing (no tick to record)

# [s] the step times a humanoid of this size walks with: 0.3 s is a fast walk's step (the
# planner's shortest re-timed swing is 0.3 s too), 2 s a very careful one. Both whole
# control ticks, so that the gait clock's phases begin on a tick.
STEP_TIME = (0.3, 2.0)
# double support: at least one control tick (the weight must move over), at most half the
# step (a longer one is standing with steps in between, and leaves the swing under 0.15 s
# at the shortest step)
MIN_DOUBLE_SUPPORT = CONTROL_TICK

# [m] the farthest a nominal landing may be from its stance foot: the inradius of the
# planner's step region (an octagon of circumradius 0.4 m, planner.limits.step_region),
# so that the command's own steps leave the footstep optimization room
MAX_STEP = 0.4 * math.cos(math.pi / 8)
NOMINAL_WIDTH = 0.18  # [m] planner.gait.Timing.width: the feet's lateral distance
# [rad] the turn of one step: half the range of the two hip yaws (+-0.7 rad each; the pelvis
# turns midway between the feet, so each hip takes half of a step's turn)
MAX_TURN_PER_STEP = 0.7

# pushes: each forks a shadow of the run (two steps of simulation, for its response), so a
# scenario with many costs that many times more; 100 is a push every 2 s of a 200 s run
MAX_PUSHES = 100
# a scenario's name is its run folder's (runs/<name>/): 100 characters leave room under the
# 255 bytes a file name may have, for the map's folders named after it
MAX_NAME = 100
# [N*s] 600 N*s is a change of velocity of 7 m/s for the 85 kg robot, ten times what any
# cell of the maps survives: no push-recovery question needs more
MAX_IMPULSE = 600.0
# [N] 20 kN: 24 times the robot's weight, the peak of a 600 N*s push over 50 ms is 19 kN
MAX_PEAK_FORCE = 20000.0
# [s] a push lasts at least one physics step (shorter ones fall between steps and act as
# nothing) and at most 10 s (a steady shove, not a push)
PUSH_DURATION = (PHYSICS_STEP, 10.0)
# [m/s] a push given as a change of velocity: 7 m/s times the 85 kg robot is 595 N*s, inside
# MAX_IMPULSE
MAX_DV = 7.0
# a push's step index: an hour of the fastest steps
MAX_STEP_INDEX = 12000


def whole_ticks(value: float, tick: float = CONTROL_TICK) -> bool:
    """Whether ``value`` [s] is a whole number of ``tick``s (to 1e-6 of a tick)."""
    return abs(value / tick - round(value / tick)) <= 1e-6


def step_of(vx: float, vy: float, step_time: float) -> float:
    """How far [m] the nominal landing lies from its stance foot for a command (planner.gait)."""
    return math.hypot(vx * step_time, NOMINAL_WIDTH + abs(vy) * step_time)

# Why each scenario field's bound is what it is, by the field's TOML path (the scenario
# reference in the docs prints them; a test checks that every bounded field has one).
FIELD_REASONS: dict[str, str] = {
    "name": "it names the run's folder: lowercase letters, digits, _ and -, at most 100 "
            "characters, a folder name on every file system",
    "duration": "an hour of simulated time; a soak is minutes, and a run's records grow "
                "with its length",
    "seed": "a 64-bit seed for numpy's generator",
    "gait.start": "within the longest run",
    "gait.step_time": "0.3 s is a fast walk's step (and the shortest re-timed swing), 2 s a "
                      "very careful one; whole control ticks",
    "gait.double_support_time": "at least one control tick, at most half the step; whole "
                                "control ticks",
    "gait.steps": "a count",
    "gait.commands[].t": "a time in the run",
    "planner.degree": "the paper uses 9; below 3 a piece cannot meet position, velocity and "
                      "acceleration at both ends",
    "planner.pieces_per_step": "the paper's 2 (double and single support), up to 4 per step",
    "planner.horizon_steps": "the paper plans 2 steps; 6 is past where a push's effect on the "
                             "plan has decayed, and the QP grows with each",
    "planner.mu": "a weight: positive",
    "planner.epsilon": "a weight: not negative",
    "planner.min_swing": "0.2 s: the swing's 6 cm lift then peaks at 30 m/s², a third of "
                         "what the leg's hip can give (planner.reach.SwingLimits); 1 s a slow "
                         "one",
    "planner.max_swing": "as min_swing",
    "planner.min_double_support": "0.1 s to move the weight over, at most 0.5 s",
    "planner.crossover_clearance": "1-10 cm between the soles as a crossed foot passes",
    "planner.max_crossing": "at most 20 cm past the stance ankle, inside the legs' reach",
    "planner.capture_steps": "1 the paper's next landing; 2 the one after it too (the QP "
                             "takes at most two changeable landings)",
    "push[].t": "a time in the run",
    "push[].impulse": "600 N·s is 7 m/s for the 85 kg robot, ten times what any map cell "
                      "survives",
    "push[].peak_force": "20 kN: 24 times the robot's weight, the peak of a 600 N·s push over "
                         "50 ms",
    "push[].duration": "at least one physics step (shorter falls between steps), at most 10 s "
                       "(a steady shove, not a push)",
    "push[].step": "a step of the gait clock; an hour of the fastest steps at most",
    "push[].at": "a fraction of the phase, from its start (0) to its end (1)",
    "push[].dv": "7 m/s times the 85 kg robot is 595 N·s, inside the impulse's bound",
    "robot.latency": "up to 50 ms, whole control ticks; typical hardware has 2-10 ms",
    "robot.mass_error": "up to 30 % per link",
    "robot.payload.mass": "up to 40 kg, half the robot's mass",
    "robot.payload.position": "within 0.5 m of the torso's frame",
    "sensors.imu_attitude_noise": "0.1 rad (6 deg) is far past any IMU in use",
    "sensors.gyro_noise": "1 rad/s is far past any gyro in use",
    "sensors.ft_force_noise": "50 N is 6 % of the robot's weight",
    "sensors.ft_torque_noise": "5 N·m is a 6 mm CoP error under the whole weight",
    "sensors.encoder_noise": "10 mrad is far past any joint encoder in use",
    "world.friction": "0.1 is ice, 2 is rubber on rubber",
}
