"""Realism: scenario sections, noise and delay as configured, the payload and the
mass errors where they belong, and no ground truth in the controller."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from pushsim.sim.cli import main
from pushsim.sim.config.controller import WholeBodyParams
from pushsim.sim.config.resources import SCENARIO_DIR
from pushsim.sim.config.scenario import ScenarioError, load_scenario
from pushsim.sim.plants.wholebody import CONTROL_EVERY, copy_run, physics
from pushsim.sim.robot.controller import Controller
from pushsim.sim.robot.conventions import turned
from pushsim.sim.robot.model import MASS, home_data, load_model
from pushsim.sim.robot.realism import (
    ATTITUDE_CORRELATION,
    PRESETS,
    Realism,
    Sensing,
    mass_factors,
    plant_model,
    realism_of,
)

pytestmark = pytest.mark.slow  # whole-body runs: not in the fast tier

DT = 0.002
BASE = """name = "r"
duration = 2.0
"""


def _scenario(tmp_path, text: str):
    path = tmp_path / "r.toml"
    path.write_text(BASE + text)
    return path


@pytest.mark.parametrize(("text", "field"), [
    ("[robot]\npreset = \"heroic\"\n", "robot.preset"),
    ("[robot]\nlatency = 0.003\n", "robot.latency"),
    ("[robot]\nlatency = -0.002\n", "robot.latency"),
    ("[robot]\nlatency = 1.0\n", "robot.latency"),
    ("[robot]\nmass_error = 0.5\n", "robot.mass_error"),
    ("[robot]\nmass_error = nan\n", "robot.mass_error"),
    ("[robot]\npayload = { mass = 0.0 }\n", "robot.payload.mass"),
    ("[robot]\npayload = { mass = 100.0 }\n", "robot.payload.mass"),
    ("[robot]\npayload = { mass = 8.0, position = [0.0, 0.0] }\n", "robot.payload.position"),
    ("[robot]\npayload = { mass = 8.0, position = [0.0, 0.0, 2.0] }\n",
     "robot.payload.position[2]"),
    ("[robot]\nwings = 2\n", "robot.wings"),
    ("[sensors]\nimu_attitude_noise = -0.1\n", "sensors.imu_attitude_noise"),
    ("[sensors]\ngyro_noise = inf\n", "sensors.gyro_noise"),
    ("[sensors]\nft_force_noise = 500.0\n", "sensors.ft_force_noise"),
    ("[sensors]\nft_torque_noise = \"big\"\n", "sensors.ft_torque_noise"),
    ("[sensors]\nencoder_noise = 0.1\n", "sensors.encoder_noise"),
    ("[world]\nfriction = 0.0\n", "world.friction"),
    ("[world]\nfriction = nan\n", "world.friction"),
])
def test_bad_realism_fields_are_refused_naming_file_and_field(tmp_path, text, field):
    path = _scenario(tmp_path, text)
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    assert any(m.startswith(f"{path}: {field}:") for m in exc.value.messages), exc.value.messages
    assert main(["check", str(path)]) == 2  # the CLI's exit for bad input


def test_the_preset_fills_what_the_scenario_leaves_out(tmp_path):
    sc = load_scenario(_scenario(tmp_path, """[robot]
preset = "realistic"
latency = 0.004
payload = { mass = 8.0, position = [-0.15, 0.0, 0.25] }
[sensors]
gyro_noise = 0.0
[world]
friction = 0.6
"""))
    real = realism_of(sc)
    want = PRESETS["realistic"]._replace(latency=0.004, gyro_noise=0.0, friction=0.6,
                                         payload_mass=8.0, payload_position=(-0.15, 0.0, 0.25))
    assert real == want
    assert realism_of(load_scenario(SCENARIO_DIR / "walk_in_place.toml")) == Realism()
    assert PRESETS["realistic"].noisy and not PRESETS["ideal"].noisy


def test_the_ideal_sensors_are_mujocos_readings():
    model = load_model()
    data = home_data(model)
    sensing = Sensing(model, Realism(), 0, DT)
    assert sensing.passthrough and sensing.read(data.sensordata) is data.sensordata


@pytest.mark.parametrize("ticks", [1, 3])
def test_latency_is_whole_ticks_exactly(ticks):
    model = load_model()
    sensing = Sensing(model, Realism(latency=ticks * DT), 0, DT)
    assert sensing.delay == ticks
    seen = []
    for k in range(10):
        sd = np.full(model.nsensordata, float(k))
        seen.append(sensing.read(sd)[0])
    # the first readings stand in for older ones; then each is `ticks` late
    assert seen == [0.0] * ticks + [float(k) for k in range(10 - ticks)]


def _channel(model, name: str) -> slice:
    s = model.sensor(name)
    adr = int(model.sensor_adr[s.id])
    return slice(adr, adr + int(model.sensor_dim[s.id]))


def test_noise_statistics_are_as_configured():
    """Over a long still run: each channel's error has zero mean and the configured sigma;
    the attitude's error has the bias as its mean and the configured sigma about it."""
    model = load_model()
    data = home_data(model)
    real = Realism(imu_attitude_noise=0.004, gyro_noise=0.01, ft_force_noise=2.0,
                   ft_torque_noise=0.2, encoder_noise=1e-4)
    sensing = Sensing(model, real, 7, DT)
    n = int(round(1000 * ATTITUDE_CORRELATION / DT))  # 1000 correlation times
    truth = data.sensordata.copy()
    q0 = truth[_channel(model, "imu_quat")]
    channels = {"imu_gyro": 0.01, "left_foot_force": 2.0, "right_foot_torque": 0.2,
                "left_knee_pos": 1e-4}
    errors = {c: np.empty((n, int(model.sensor(c).dim[0]))) for c in channels}
    turn = np.empty((n, 3))
    q_inv, dq, v = np.empty(4), np.empty(4), np.empty(3)
    mujoco.mju_negQuat(q_inv, q0)
    spans = {c: _channel(model, c) for c in (*channels, "imu_quat")}
    for k in range(n):
        out = sensing.read(truth)
        for c in channels:
            errors[c][k] = out[spans[c]] - truth[spans[c]]
        mujoco.mju_mulQuat(dq, out[spans["imu_quat"]], q_inv)  # world-frame turn
        mujoco.mju_quat2Vel(v, dq, 1.0)
        turn[k] = v
    for c, sigma in channels.items():
        e = errors[c]
        np.testing.assert_allclose(e.std(axis=0), sigma, rtol=0.03)
        np.testing.assert_allclose(e.mean(axis=0), 0.0, atol=4 * sigma / math.sqrt(n))
    # the wander is slow, so its estimates are of about 1000 / 2 independent samples: the
    # sigma's to 3.4 %, the mean's to 0.25 mrad (1 sigma); checked to 3.5 of those
    np.testing.assert_allclose(turn.mean(axis=0), sensing.imu_bias, atol=3.5 * 0.00025)
    np.testing.assert_allclose(turn.std(axis=0), 0.004, rtol=3.5 * 0.034)
    assert np.abs(sensing.imu_bias).max() > 1e-4  # a bias was drawn
    # smooth: from tick to tick the attitude moves far less than its spread
    assert np.abs(np.diff(turn, axis=0)).max() < 0.01 * 0.004 * 10


def test_each_seed_draws_its_own_noise_and_the_same_seed_the_same():
    model = load_model()
    data = home_data(model)
    real = PRESETS["realistic"]
    a, b, c = (Sensing(model, real, s, DT) for s in (3, 3, 4))
    ra = [a.read(data.sensordata).copy() for _ in range(20)]
    rb = [b.read(data.sensordata).copy() for _ in range(20)]
    rc = [c.read(data.sensordata).copy() for _ in range(20)]
    np.testing.assert_array_equal(np.array(ra), np.array(rb))
    assert not np.array_equal(np.array(ra), np.array(rc))
    fa, fb = (mass_factors(model, 0.05, s) for s in (3, 4))
    assert fa == mass_factors(model, 0.05, 3) and fa != fb
    assert all(0.95 <= f <= 1.05 for f in fa.values()) and len(set(fa.values())) == len(fa)


def _realistic_walk(tmp_path, extra: str = ""):
    return load_scenario(_scenario(tmp_path, """[gait]
steps = 1
[robot]
preset = "realistic"
payload = { mass = 8.0, position = [-0.15, 0.0, 0.25] }
[world]
friction = 0.6
""" + extra))


def test_payload_and_friction_reach_the_simulator_and_not_the_controller(tmp_path):
    sc = _realistic_walk(tmp_path)
    plant = plant_model(sc)
    assert float(plant.body_subtreemass[1]) == pytest.approx(MASS + 8.0, abs=1e-9)
    torso = plant.body("torso").id
    ideal = load_model()
    com = (ideal.body_mass[torso] * ideal.body_ipos[torso] + 8.0 * np.array([-0.15, 0, 0.25])) \
        / (ideal.body_mass[torso] + 8.0)
    np.testing.assert_allclose(plant.body_ipos[torso], com, atol=1e-12)
    for g in ("left_sole", "right_sole", "floor"):
        assert plant.geom_friction[plant.geom(g).id, 0] == 0.6
    data = home_data(plant)
    ctl = Controller(plant, data, sc, WholeBodyParams(), "inprocess", True, True)
    try:
        factors = mass_factors(plant, 0.05, sc.seed)
        want = sum(float(ideal.body_mass[ideal.body(n).id]) * f for n, f in factors.items())
        assert ctl.ik.mass == pytest.approx(want, abs=1e-9)  # the errors, and no payload
        assert abs(ctl.ik.mass - MASS) < 0.05 * MASS
        pin_mass = sum(i.mass for i in ctl.estimator.model.inertias)
        assert pin_mass == pytest.approx(want, abs=1e-9)
        # the simulator's model itself has the true masses (payload aside)
        others = [b for b in range(1, plant.nbody) if b != torso]
        np.testing.assert_array_equal(plant.body_mass[others], ideal.body_mass[others])
    finally:
        ctl.client.close()


TRUTH = ("qpos", "qvel", "qacc", "xpos", "xquat", "xmat", "xipos", "ximat", "site_xpos",
         "site_xmat", "geom_xpos", "geom_xmat", "subtree_com", "subtree_linvel",
         "subtree_angmom", "cinert", "cvel", "cacc", "cfrc_int", "cfrc_ext", "qfrc_actuator",
         "actuator_force", "xfrc_applied")


@pytest.mark.parametrize("preset", ["ideal", "realistic"])
def test_the_controller_reads_no_ground_truth(tmp_path, preset):
    """The controller's joint targets are the same from an MjData whose true state has been
    scrambled after the sensors were read: all it reads is data.sensordata."""
    sc = _realistic_walk(tmp_path).replace(robot={"preset": preset})
    model = plant_model(sc)
    data = home_data(model)
    ctl = Controller(model, data, sc, WholeBodyParams(), "inprocess", True, True)
    dt = CONTROL_EVERY * model.opt.timestep
    rng = np.random.default_rng(0)
    try:
        for k in range(int(round(1.6 / dt))):  # into the first step's single support
            ctl.step(k * dt, data, dt)
            physics(model, data, (), [])
        for k in range(int(round(1.6 / dt)), int(round(1.6 / dt)) + 3):
            twin, scrambled = copy_run(ctl, model, data)  # the same controller, twice
            for name in TRUTH:
                arr = getattr(scrambled, name)
                arr[...] = rng.normal(0.0, 5.0, arr.shape)
            try:
                ctl.step(k * dt, data, dt)
                twin.step(k * dt, scrambled, dt)
            finally:
                twin.client.close()
            np.testing.assert_array_equal(scrambled.ctrl, data.ctrl)
            physics(model, data, (), [])
    finally:
        ctl.client.close()


def test_a_realistic_run_is_reproducible_and_records_its_settings(tmp_path):
    """Lockstep, same seed: bit for bit; another seed: other noise; summary.json says what
    was in force. Through the CLI's --robot, which the scenario's fields still override."""
    import json

    path = _scenario(tmp_path, "[gait]\nsteps = 1\n[sensors]\ngyro_noise = 0.05\n")
    runs = []
    for seed, out in ((0, "a"), (0, "b"), (1, "c")):
        p = tmp_path / f"s{seed}.toml"
        p.write_text(path.read_text().replace('duration = 2.0', f'duration = 2.0\nseed = {seed}'))
        assert main(["run", str(p), "--robot", "realistic", "--no-log",
                     "--out", str(tmp_path / out)]) == 0
        runs.append(json.loads((tmp_path / out / "summary.json").read_text()))
    robot = runs[0]["robot"]
    assert robot["preset"] == "realistic" and robot["latency_s"] == 0.002
    assert robot["sensors"]["gyro_noise_rad_s"] == 0.05  # the scenario's field wins
    assert robot["sensors"]["ft_force_noise_n"] == PRESETS["realistic"].ft_force_noise
    assert robot["friction"] == 1.0 and robot["payload"] is None
    wall = {"wall_time", "realtime_factor", "machine", "control_tick_ms", "qp_solve_ms",
            "cycle_ms", "latency_ms"}

    def verdict(x):
        if isinstance(x, dict):
            return {k: verdict(v) for k, v in x.items() if k not in wall}
        return [verdict(v) for v in x] if isinstance(x, list) else x

    assert verdict(runs[0]) == verdict(runs[1])  # the same seed: the same run
    assert runs[0]["landing_error_m"] != runs[2]["landing_error_m"]  # another: other noise
    assert not runs[0]["fell"]


def test_the_estimator_learns_the_imus_tilt_error_from_the_flat_soles():
    """Standing, an IMU biased by (4, -3) mrad: the estimator finds the bias from the soles
    and its CoM comes back to the true one; a sole on its edge (50 mrad) is not learnt."""
    from pushsim.sim.robot.estimator import ComEstimator
    from pushsim.sim.robot.sensors import SensorMap

    model = load_model()
    data = home_data(model)
    sensors = SensorMap(model)
    holds = [data.site_xpos[model.site(f"{s}_sole_site").id][:2].copy() for s in ("left", "right")]
    sd = data.sensordata.copy()
    q_imu = sensors.quat
    sd[q_imu:q_imu + 4] = turned(data.sensordata[q_imu:q_imu + 4], (0.004, -0.003, 0.0))
    est = ComEstimator(level_time=0.5)
    first = None
    for _ in range(int(5.0 / DT)):
        r = sensors.read(sd, est, holds)
        x, _ = est.update(r.quat, r.q, holds, [0.5, 0.5], DT)
        first = x if first is None else first
        est.level([0.5, 0.5], DT)
    np.testing.assert_allclose(est.tilt_error, [0.004, -0.003], atol=2e-5)
    assert np.linalg.norm(first - data.subtree_com[1][:2]) > 2e-3  # the bias moved it
    np.testing.assert_allclose(x, data.subtree_com[1][:2], atol=1e-4)
    edge = ComEstimator(level_time=0.5)
    sd[q_imu:q_imu + 4] = turned(data.sensordata[q_imu:q_imu + 4], (0.05, 0.0, 0.0))
    for _ in range(100):
        r = sensors.read(sd, edge, holds)
        edge.level([0.5, 0.5], DT)
    np.testing.assert_array_equal(edge.tilt_error, 0.0)
