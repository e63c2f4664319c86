"""What a real robot faces: sensor noise, latency, model error, a payload, the floor.

A scenario's ``[robot]``, ``[sensors]`` and ``[world]`` sections, resolved against the
robot preset into one :class:`Realism`, reach the run in three places:

* the simulator's model (:func:`plant_model`): the payload on the torso and the floor's
  friction. The controller is never told of either;
* the controller's own models (:func:`mass_factors`): the IK's MuJoCo model and the
  estimator's Pinocchio model carry the same per-link mass errors;
* the sensors (:class:`Sensing`): every reading the controller gets passes through
  noise and a delay line of whole control ticks.

Every random draw comes from the scenario's ``seed`` through its own stream
(``STREAMS``), so lockstep runs are bit-for-bit reproducible for a seed, and one
setting's draws do not move when another is changed. The ``ideal`` preset draws
nothing and delays nothing: its readings are MuJoCo's, bit for bit.

The ``realistic`` preset's values, each 1 sigma, and where they come from:

* IMU attitude 0.005 rad (0.3°) per axis, and a constant bias of the same size: the
  typical dynamic roll/pitch error of a MEMS attitude reference of the class humanoids
  carry (Xsens MTi 100-series user manual, MT0605P, "Orientation performance
  specification": 0.3° RMS dynamic, 0.2° static);
* gyro 0.002 rad/s: a noise density of 0.007 °/s/√Hz (Xsens MTi-1 datasheet)
  sampled at 500 Hz (a 250 Hz band: 0.11 °/s);
* ankle force/torque 2 N and 0.1 N·m per axis: about 0.1 % of the full scale of a
  strain-gauge six-axis sensor sized for an 85 kg robot's ankle (ATI Mini85 class,
  ±1900 N and ±80 N·m), the order of such sensors' noise;
* encoders 1e-4 rad: a motor-side encoder read through a harmonic drive, whose
  transmission error is about 1 arcmin (2.9e-4 rad; Harmonic Drive CSF/CSD catalogues),
  as zero-mean noise of a third of that;
* latency one control tick (2 ms): sensors read over the bus at the start of a tick,
  the joint commands of that reading sent at the start of the next, as a 500 Hz
  EtherCAT control stack does;
* link masses within ±5 %: an assumed CAD-against-scale error per link (the preset's
  only value not from a datasheet).

The floor's friction is the world's, not the robot's: no preset sets it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np

from pushsim.sim.config.scenario import Scenario
from pushsim.sim.robot.conventions import turned
from pushsim.sim.robot.model import load_model

PAYLOAD_SIZE = 0.2  # [m] the payload is a uniform cube of this side
# [s] correlation time of the IMU attitude's error. An attitude reference integrates its
# gyro at a high rate and corrects the drift from its accelerometer over seconds, so its
# error is low-frequency and smooth: its datasheet RMS is a slow wander (and, during
# accelerations, a lag), not a new draw every 2 ms. From tick to tick its output moves
# by the gyro's angle random walk, 0.007 deg/s/sqrt(Hz) x sqrt(2 ms) = 5e-6 rad. White
# attitude noise of 0.3 deg at 500 Hz would be a CoM that jumps 4 mm every tick (a first-
# order Gauss-Markov wander of 0.5 s, 0.4 mm), which no such sensor shows; the wander here
# is second order, moving about sigma / tau = 0.01 rad/s.
ATTITUDE_CORRELATION = 0.5
# independent random streams per setting: (seed, stream) seeds each generator
STREAMS = {"sensors": 1, "imu_bias": 2, "masses": 3}


class Realism(NamedTuple):
    """The settings in force for a run (what ``summary.json`` records as ``robot``)."""

    preset: str = "ideal"
    latency: float = 0.0  # [s], whole control ticks
    payload_mass: float = 0.0  # [kg]
    payload_position: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [m] torso frame
    mass_error: float = 0.0  # relative, per link
    imu_attitude_noise: float = 0.0  # [rad] 1 sigma, and a bias of the same size
    gyro_noise: float = 0.0  # [rad/s]
    ft_force_noise: float = 0.0  # [N]
    ft_torque_noise: float = 0.0  # [N·m]
    encoder_noise: float = 0.0  # [rad]
    friction: float = 1.0  # floor sliding friction

    @property
    def noisy(self) -> bool:
        """Whether any reading is perturbed."""
        return any(v > 0.0 for v in (self.imu_attitude_noise, self.gyro_noise,
                                     self.ft_force_noise, self.ft_torque_noise,
                                     self.encoder_noise))

    def as_dict(self) -> dict:
        """The settings as summary.json writes them."""
        return {
            "preset": self.preset, "latency_s": self.latency,
            "payload": ({"mass_kg": self.payload_mass, "position_m": list(self.payload_position)}
                        if self.payload_mass > 0.0 else None),
            "mass_error": self.mass_error,
            "sensors": {"imu_attitude_noise_rad": self.imu_attitude_noise,
                        "gyro_noise_rad_s": self.gyro_noise,
                        "ft_force_noise_n": self.ft_force_noise,
                        "ft_torque_noise_nm": self.ft_torque_noise,
                        "encoder_noise_rad": self.encoder_noise},
            "friction": self.friction,
        }


PRESETS = {
    "ideal": Realism(),
    "realistic": Realism(preset="realistic", latency=0.002, mass_error=0.05,
                         imu_attitude_noise=0.005, gyro_noise=0.002, ft_force_noise=2.0,
                         ft_torque_noise=0.1, encoder_noise=1e-4),
}


def realism_of(scenario: Scenario) -> Realism:
    """The scenario's settings: its robot preset, with every field it gives in place."""
    robot, sensors = scenario.robot, scenario.sensors
    out = PRESETS[robot.preset]._replace(friction=scenario.world.friction)
    given = {k: v for k, v in {"latency": robot.latency, "mass_error": robot.mass_error,
                               **sensors.model_dump()}.items() if v is not None}
    out = out._replace(**given)
    if robot.payload is not None:
        x, y, z = robot.payload.position
        out = out._replace(payload_mass=robot.payload.mass,
                           payload_position=(x, y, z))
    return out


def plant_model(scenario: Scenario) -> mujoco.MjModel:
    """The simulator's model of the scenario: the scene with its payload and floor friction."""
    model = load_model()
    real = realism_of(scenario)
    if real.payload_mass > 0.0:
        add_payload(model, "torso", real.payload_mass, np.array(real.payload_position))
    if real.friction != 1.0:
        set_friction(model, real.friction)
    return model


def add_payload(model: mujoco.MjModel, body: str, mass: float, position: np.ndarray) -> None:
    """Fold a uniform cube of ``mass`` centred at ``position`` (body frame) into ``body``.

    The body's mass, centre of mass and inertia become those of the two together
    (the parallel-axis theorem; the principal axes re-found), and the model's derived
    constants are recomputed.
    """
    b = model.body(body).id
    m0, c0 = float(model.body_mass[b]), model.body_ipos[b].copy()
    flat = np.empty(9)
    mujoco.mju_quat2Mat(flat, model.body_iquat[b])
    rot = flat.reshape(3, 3)
    inertia0 = rot @ np.diag(model.body_inertia[b]) @ rot.T  # about c0, body axes
    m = m0 + mass
    c = (m0 * c0 + mass * position) / m

    def shifted(inertia: np.ndarray, mi: float, at: np.ndarray) -> np.ndarray:
        d = at - c
        return inertia + mi * (d @ d * np.eye(3) - np.outer(d, d))

    cube = mass * PAYLOAD_SIZE**2 / 6.0 * np.eye(3)
    total = shifted(inertia0, m0, c0) + shifted(cube, mass, position)
    values, axes = np.linalg.eigh(total)
    if np.linalg.det(axes) < 0.0:
        axes[:, 0] = -axes[:, 0]
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, axes.flatten())
    model.body_mass[b], model.body_ipos[b] = m, c
    model.body_inertia[b], model.body_iquat[b] = values, quat
    data = mujoco.MjData(model)
    mujoco.mj_setConst(model, data)


def set_friction(model: mujoco.MjModel, friction: float) -> None:
    """The sliding friction of the floor and of every geom that touches it.

    The soles have contact priority over the floor (models/e2dr), so their own
    coefficient is the one in force; the floor and the other collision geoms get it too.
    """
    touching = model.geom_contype > 0
    model.geom_friction[touching, 0] = friction
    model.geom_friction[model.geom("floor").id, 0] = friction


def mass_factors(model: mujoco.MjModel, mass_error: float, seed: int) -> dict[str, float]:
    """Per body of ``model``, the controller's mass over the true one, by name.

    Uniform within ±``mass_error``, from the scenario's seed; the world body is left
    out. With no error, every factor is 1 and nothing is drawn.
    """
    names = [model.body(i).name for i in range(1, model.nbody)]
    if mass_error <= 0.0:
        return dict.fromkeys(names, 1.0)
    rng = np.random.default_rng([seed, STREAMS["masses"]])
    draws = rng.uniform(-mass_error, mass_error, len(names))
    return {n: 1.0 + float(d) for n, d in zip(names, draws, strict=True)}


def scale_masses(model: mujoco.MjModel, factors: dict[str, float]) -> None:
    """Scale each named body's mass and inertia (the same density error) in a MuJoCo model."""
    changed = False
    for name, f in factors.items():
        if f != 1.0:
            b = model.body(name).id
            model.body_mass[b] *= f
            model.body_inertia[b] *= f
            changed = True
    if changed:
        mujoco.mj_setConst(model, mujoco.MjData(model))


class Sensing:
    """The sensor readings as the controller gets them: noisy, and late by whole ticks.

    ``read(sensordata)`` takes this tick's ``data.sensordata`` and returns the vector
    the controller sees: with noise added per channel (the IMU's attitude turned by its
    constant bias and a smooth wandering error, ``ATTITUDE_CORRELATION``; the gyro, F/T and
    encoders additive white Gaussian) and
    ``latency`` ticks old (the first readings of a run stand in for older ones). With
    no noise and no delay it returns the data itself, untouched.

    Args:
        model: The simulator's model (the sensors' addresses).
        real: The settings in force.
        seed: The scenario's seed.
        dt: The control tick [s].
    """

    def __init__(self, model: mujoco.MjModel, real: Realism, seed: int, dt: float):
        def span(name: str) -> slice:
            s = model.sensor(name)
            adr = int(model.sensor_adr[s.id])
            return slice(adr, adr + int(model.sensor_dim[s.id]))

        self.real = real
        self.delay = int(round(real.latency / dt))
        self._quat = span("imu_quat")
        self._sigma = np.zeros(model.nsensordata)
        self._sigma[span("imu_gyro")] = real.gyro_noise
        for side in ("left", "right"):
            self._sigma[span(f"{side}_foot_force")] = real.ft_force_noise
            self._sigma[span(f"{side}_foot_torque")] = real.ft_torque_noise
        for j in range(1, model.njnt):
            self._sigma[span(f"{model.joint(j).name}_pos")] = real.encoder_noise
        self._rng = np.random.default_rng([seed, STREAMS["sensors"]])
        bias_rng = np.random.default_rng([seed, STREAMS["imu_bias"]])
        self.imu_bias = (bias_rng.normal(0.0, real.imu_attitude_noise, 3)
                         if real.imu_attitude_noise > 0.0 else np.zeros(3))
        # the attitude's wander: a Gauss-Markov process of sigma s = sqrt(2) sigma, low-passed
        # with the same time constant (so smooth: its rate is about sigma / tau); the
        # low-passed one has the configured sigma. Started in their stationary spread:
        # var(slow) = s^2 / 2, cov(drive, slow) = var(slow).
        self._decay = math.exp(-dt / ATTITUDE_CORRELATION)
        self._drive = math.sqrt(1.0 - self._decay**2)
        sigma = real.imu_attitude_noise
        slow = bias_rng.normal(0.0, sigma, 3) if sigma > 0.0 else np.zeros(3)
        drive = slow + (bias_rng.normal(0.0, sigma, 3) if sigma > 0.0 else 0.0)
        self._wander = (drive, slow)
        self._line: list[np.ndarray] = []

    @property
    def passthrough(self) -> bool:
        """Readings are MuJoCo's as they are (the ideal robot)."""
        return self.delay == 0 and not self.real.noisy

    def read(self, sensordata: np.ndarray) -> np.ndarray:
        """What the controller reads this tick (a new array unless ``passthrough``)."""
        if self.passthrough:
            return sensordata
        reading = sensordata.copy()
        if self.real.noisy:
            reading += self._rng.normal(0.0, 1.0, reading.size) * self._sigma
            drive, slow = self._wander
            drive[:] = self._decay * drive + self._drive * self._rng.normal(
                0.0, math.sqrt(2.0) * self.real.imu_attitude_noise, 3)
            slow += (1.0 - self._decay) * (drive - slow)
            # the attitude turned about the world axes by its error
            reading[self._quat] = turned(sensordata[self._quat], self.imu_bias + slow)
        if self.delay == 0:
            return reading
        self._line.append(reading)
        if len(self._line) <= self.delay:  # the run's first readings stand in for older
            return self._line[0]
        return self._line.pop(0)
