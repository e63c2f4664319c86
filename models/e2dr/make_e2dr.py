"""Generate ``e2dr.xml``, the E2-DR-class humanoid, from the tables below.

The MJCF is the artefact users load; this script is how it was derived. Every
number in the model comes from one of the tables here (segment geometry and
mass, joint ranges, servo parameters), and the ``home`` keyframe is solved, not
typed: the pelvis is placed so that the top of the head is at ``HEIGHT`` and
the whole-body CoM lies above the midpoint of the two ankles, with both soles
flat on the floor. ``tests/test_model.py`` re-runs this script and fails if the
committed ``e2dr.xml`` differs from what it produces.

Run from anywhere::

    python models/e2dr/make_e2dr.py          # rewrites e2dr.xml next to this file

Conventions: x forward, y left, z up; SI units; every body has an explicit
``<inertial>`` computed from a solid primitive of the stated mass and size.
"""

from __future__ import annotations

import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

HERE = Path(__file__).resolve().parent
HEIGHT = 1.68  # [m] top of head above the floor in the home pose
SIDES = {"left": 1.0, "right": -1.0}

# --- geometry [m] ------------------------------------------------------------
HIP_Y = 0.09  # lateral offset of each hip centre from the pelvis origin
THIGH = 0.40  # hip centre to knee axis
SHANK = 0.38  # knee axis to ankle axis
ANKLE_Z = 0.09  # ankle axis above the sole
SOLE = (0.22, 0.12, 0.02)  # sole box: length, width, thickness
SOLE_X = 0.03  # sole centre ahead of the ankle: heel edge 0.08 behind, toe 0.14 ahead
LEG_GEOMS = ("thigh_geom", "shank_geom", "sole")  # each leg's collision geoms
LEG_PAIRS = tuple((a, b) for a in LEG_GEOMS for b in LEG_GEOMS)  # left x right
LEG_FRICTION = "0.3 0.3 0.005 0.0001 0.0001"  # shell on shell
WAIST_Z = 0.14  # torso yaw/pitch axes above the pelvis origin
SHOULDER = (0.0, 0.15, 0.38)  # scapula axis in the torso frame (y mirrored)
NECK_Z = 0.47  # head pitch axis above the torso joint
HEAD = (0.20, 0.18, 0.24)  # head box, centre 0.13 above the neck axis
HEAD_CZ = 0.13
UPPER_ARM = 0.28
FOREARM = 0.26  # elbow to wrist pitch axis (split 0.12 + 0.14 by the forearm twist)
HAND = 0.12


class Segment(NamedTuple):
    """A body's mass and the solid primitive its inertia is computed from."""

    mass: float  # [kg]
    com: tuple[float, float, float]  # [m] in the body frame
    box: tuple[float, float, float]  # [m] full extents of the solid box


# Mass budget [kg] (README "Mass distribution" explains the split): 85.0 total.
PELVIS = Segment(12.0, (0.0, 0.0, 0.03), (0.20, 0.30, 0.16))
TORSO_YAW = Segment(2.0, (0.0, 0.0, 0.0), (0.16, 0.20, 0.08))
TORSO = Segment(23.2, (-0.02, 0.0, 0.20), (0.26, 0.40, 0.42))
HEAD_SEG = Segment(3.0, (0.02, 0.0, HEAD_CZ), HEAD)
LEG = {
    "hip_yaw_link": Segment(1.2, (0.0, 0.0, 0.03), (0.10, 0.08, 0.08)),
    "hip_roll_link": Segment(1.8, (0.0, 0.0, 0.0), (0.12, 0.10, 0.10)),
    "thigh": Segment(7.0, (0.0, 0.0, -0.17), (0.14, 0.14, THIGH)),
    "shank": Segment(4.5, (0.0, 0.0, -0.15), (0.11, 0.11, SHANK)),
    "ankle_link": Segment(0.4, (0.0, 0.0, 0.0), (0.06, 0.06, 0.06)),
    "foot": Segment(1.6, (SOLE_X, 0.0, -0.06), (SOLE[0], SOLE[1], 0.06)),
}
ARM = {
    "scapula": Segment(0.8, (0.0, 0.03, 0.0), (0.08, 0.10, 0.08)),
    "shoulder_pitch_link": Segment(0.5, (0.0, 0.0, 0.0), (0.08, 0.08, 0.08)),
    "shoulder_roll_link": Segment(0.5, (0.0, 0.0, -0.02), (0.08, 0.08, 0.08)),
    "upper_arm": Segment(1.6, (0.0, 0.0, -0.13), (0.08, 0.08, UPPER_ARM)),
    "forearm": Segment(1.1, (0.0, 0.0, -0.08), (0.07, 0.07, 0.16)),
    "wrist_yaw_link": Segment(0.5, (0.0, 0.0, -0.06), (0.06, 0.06, 0.14)),
    "wrist_pitch_link": Segment(0.25, (0.0, 0.0, 0.0), (0.05, 0.05, 0.05)),
    "hand": Segment(0.5, (0.0, 0.0, -0.06), (0.04, 0.09, HAND)),
    "finger": Segment(0.15, (0.0, 0.0, -0.03), (0.02, 0.08, 0.06)),
}


class Servo(NamedTuple):
    """Position servo and drive parameters of one joint kind."""

    kp: float  # [N·m/rad]
    kv: float  # [N·m·s/rad]
    torque: float  # [N·m] symmetric force range
    armature: float  # [kg·m²] reflected rotor inertia
    range: tuple[float, float]  # [rad] for the left side; right side mirrored if roll/yaw


SERVOS: dict[str, Servo] = {
    "hip_yaw": Servo(9000, 75, 150, 0.15, (-0.7, 0.7)),
    "hip_roll": Servo(18000, 120, 300, 0.25, (-0.4, 0.6)),
    "hip_pitch": Servo(18000, 120, 300, 0.25, (-2.0, 0.8)),
    "knee": Servo(18000, 120, 350, 0.25, (0.0, 2.4)),
    "ankle_pitch": Servo(12000, 75, 250, 0.15, (-1.0, 0.8)),
    "ankle_roll": Servo(9000, 60, 150, 0.10, (-0.5, 0.5)),
    "torso_yaw": Servo(6000, 60, 150, 0.15, (-1.0, 1.0)),
    "torso_pitch": Servo(12000, 100, 300, 0.25, (-0.3, 1.2)),
    "head_pitch": Servo(100, 3, 20, 0.01, (-0.8, 0.8)),
    "scapula_yaw": Servo(400, 10, 100, 0.05, (-0.5, 0.5)),
    "shoulder_pitch": Servo(400, 10, 100, 0.05, (-3.0, 1.2)),
    "shoulder_roll": Servo(400, 10, 100, 0.05, (-0.3, 2.8)),
    "shoulder_yaw": Servo(200, 5, 60, 0.03, (-2.0, 2.0)),
    "elbow_pitch": Servo(300, 8, 80, 0.04, (-2.4, 0.0)),
    "wrist_yaw": Servo(60, 2, 25, 0.01, (-2.0, 2.0)),
    "wrist_pitch": Servo(60, 2, 25, 0.01, (-1.2, 1.2)),
    "wrist_roll": Servo(60, 2, 25, 0.01, (-0.8, 0.8)),
    "gripper": Servo(20, 0.5, 10, 0.005, (0.0, 1.0)),
}
MIRRORED = {"hip_yaw", "hip_roll", "ankle_roll", "scapula_yaw", "shoulder_roll",
            "shoulder_yaw", "wrist_yaw", "wrist_roll"}
AXES = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}

# Home pose: arms slightly abducted and bent; legs solved in solve_home().
HOME_ARM = {"shoulder_roll": 0.12, "elbow_pitch": -0.35}


def fmt(*values: float) -> str:
    """Format numbers compactly and reproducibly for the MJCF."""
    return " ".join(f"{v:.6g}" if abs(v) > 1e-12 else "0" for v in values)


def box_inertia(seg: Segment) -> tuple[float, float, float]:
    """Principal moments [kg·m²] of a solid box of the segment's mass."""
    sx, sy, sz = seg.box
    k = seg.mass / 12.0
    return (k * (sy**2 + sz**2), k * (sx**2 + sz**2), k * (sx**2 + sy**2))


def mirror(v: tuple[float, float, float], s: float) -> tuple[float, float, float]:
    return (v[0], s * v[1], v[2])


def add_body(parent: ET.Element, name: str, pos, seg: Segment, s: float = 1.0,
             **attrib: str) -> ET.Element:
    body = ET.SubElement(parent, "body", name=name, pos=fmt(*pos), **attrib)
    ET.SubElement(body, "inertial", pos=fmt(*mirror(seg.com, s)), mass=fmt(seg.mass),
                  diaginertia=fmt(*box_inertia(seg)))
    return body


def add_joint(body: ET.Element, name: str, kind: str, axis: str, s: float) -> None:
    lo, hi = SERVOS[kind].range
    if s < 0 and kind in MIRRORED:
        lo, hi = -hi, -lo
    ET.SubElement(body, "joint", name=name, axis=AXES[axis], range=fmt(lo, hi),
                  armature=fmt(SERVOS[kind].armature))


def geom(body: ET.Element, cls: str, **attrib: str) -> None:
    ET.SubElement(body, "geom", attrib={"class": cls, **attrib})


def capsule(body: ET.Element, cls: str, a, b, r: float, **attrib: str) -> None:
    geom(body, cls, type="capsule", fromto=fmt(*a, *b), size=fmt(r), **attrib)


def build_leg(pelvis: ET.Element, side: str, joints: list[tuple[str, str]]) -> None:
    s = SIDES[side]
    n = lambda part: f"{side}_{part}"  # noqa: E731
    yaw = add_body(pelvis, n("hip_yaw_link"), (0, s * HIP_Y, 0), LEG["hip_yaw_link"], s)
    add_joint(yaw, n("hip_yaw"), "hip_yaw", "z", s)
    geom(yaw, "visual", type="cylinder", size="0.045 0.04", pos="0 0 0.04")
    roll = add_body(yaw, n("hip_roll_link"), (0, 0, 0), LEG["hip_roll_link"], s)
    add_joint(roll, n("hip_roll"), "hip_roll", "x", s)
    geom(roll, "visual", type="cylinder", size="0.05 0.06", quat="0.7071068 0 0.7071068 0")
    thigh = add_body(roll, n("thigh"), (0, 0, 0), LEG["thigh"], s)
    add_joint(thigh, n("hip_pitch"), "hip_pitch", "y", s)
    capsule(thigh, "visual", (0, 0, -0.03), (0, 0, -THIGH + 0.05), 0.065)
    capsule(thigh, "collision", (0, 0, -0.06), (0, 0, -THIGH + 0.06), 0.06, name=n("thigh_geom"))
    shank = add_body(thigh, n("shank"), (0, 0, -THIGH), LEG["shank"], s)
    add_joint(shank, n("knee"), "knee", "y", s)
    capsule(shank, "visual", (0, 0, 0), (0, 0, -SHANK + 0.05), 0.05)
    capsule(shank, "collision", (0, 0, 0), (0, 0, -SHANK + 0.07), 0.05, name=n("shank_geom"))
    ankle = add_body(shank, n("ankle_link"), (0, 0, -SHANK), LEG["ankle_link"], s)
    add_joint(ankle, n("ankle_pitch"), "ankle_pitch", "y", s)
    geom(ankle, "visual", type="cylinder", size="0.03 0.035", quat="0.7071068 0.7071068 0 0")
    foot = add_body(ankle, n("foot"), (0, 0, 0), LEG["foot"], s)
    add_joint(foot, n("ankle_roll"), "ankle_roll", "x", s)
    half = (SOLE[0] / 2, SOLE[1] / 2, SOLE[2] / 2)
    sole_z = -ANKLE_Z + half[2]
    geom(foot, "visual", type="box", size=fmt(half[0], half[1], 0.03),
         pos=fmt(SOLE_X, 0, -ANKLE_Z + 0.03))
    geom(foot, "sole", name=n("sole"), type="box", size=fmt(*half), pos=fmt(SOLE_X, 0, sole_z))
    ET.SubElement(foot, "site", name=n("ankle"), size="0.01")
    ET.SubElement(foot, "site", name=n("sole_site"), pos=fmt(0, 0, -ANKLE_Z), size="0.01")
    joints += [(n(k), k) for k in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch",
                                   "ankle_roll")]


def build_arm(torso: ET.Element, side: str, joints: list[tuple[str, str]]) -> None:
    s = SIDES[side]
    n = lambda part: f"{side}_{part}"  # noqa: E731
    scap = add_body(torso, n("scapula"), mirror(SHOULDER, s), ARM["scapula"], s)
    add_joint(scap, n("scapula_yaw"), "scapula_yaw", "z", s)
    geom(scap, "visual", type="box", size="0.04 0.04 0.04", pos=fmt(0, s * 0.03, 0))
    sp = add_body(scap, n("shoulder_pitch_link"), (0, s * 0.07, 0), ARM["shoulder_pitch_link"], s)
    add_joint(sp, n("shoulder_pitch"), "shoulder_pitch", "y", s)
    geom(sp, "visual", type="sphere", size="0.05")
    sr = add_body(sp, n("shoulder_roll_link"), (0, 0, 0), ARM["shoulder_roll_link"], s)
    add_joint(sr, n("shoulder_roll"), "shoulder_roll", "x", s)
    ua = add_body(sr, n("upper_arm"), (0, 0, 0), ARM["upper_arm"], s)
    add_joint(ua, n("shoulder_yaw"), "shoulder_yaw", "z", s)
    capsule(ua, "visual", (0, 0, -0.05), (0, 0, -UPPER_ARM + 0.03), 0.045)
    capsule(ua, "collision", (0, 0, -0.05), (0, 0, -UPPER_ARM + 0.03), 0.045)
    fa = add_body(ua, n("forearm"), (0, 0, -UPPER_ARM), ARM["forearm"], s)
    add_joint(fa, n("elbow_pitch"), "elbow_pitch", "y", s)
    capsule(fa, "visual", (0, 0, 0), (0, 0, -0.12), 0.04)
    capsule(fa, "collision", (0, 0, 0), (0, 0, -0.12), 0.04)
    wy = add_body(fa, n("wrist_yaw_link"), (0, 0, -0.12), ARM["wrist_yaw_link"], s)
    add_joint(wy, n("wrist_yaw"), "wrist_yaw", "z", s)
    capsule(wy, "visual", (0, 0, 0), (0, 0, -0.12), 0.035)
    wp = add_body(wy, n("wrist_pitch_link"), (0, 0, -(FOREARM - 0.12)), ARM["wrist_pitch_link"], s)
    add_joint(wp, n("wrist_pitch"), "wrist_pitch", "y", s)
    geom(wp, "visual", type="sphere", size="0.03")
    hand = add_body(wp, n("hand"), (0, 0, 0), ARM["hand"], s)
    add_joint(hand, n("wrist_roll"), "wrist_roll", "x", s)
    geom(hand, "visual", type="box", size="0.02 0.045 0.05", pos="0 0 -0.055")
    geom(hand, "collision", type="box", size="0.02 0.045 0.05", pos="0 0 -0.055")
    ET.SubElement(hand, "site", name=n("palm"), pos="0 0 -0.06", size="0.01")
    finger = add_body(hand, n("finger"), (0.025, 0, -0.07), ARM["finger"], s)
    add_joint(finger, n("gripper"), "gripper", "y", s)
    geom(finger, "visual", type="box", size="0.008 0.04 0.03", pos="0 0 -0.03")
    joints += [(n(k), k) for k in ("scapula_yaw", "shoulder_pitch", "shoulder_roll",
                                   "shoulder_yaw", "elbow_pitch", "wrist_yaw", "wrist_pitch",
                                   "wrist_roll", "gripper")]


def build_tree() -> tuple[ET.Element, list[tuple[str, str]]]:
    """The MJCF without keyframe, and the (joint name, servo kind) list in tree order."""
    root = ET.Element("mujoco", model="e2dr")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(root, "option", timestep="0.001", integrator="implicitfast", cone="elliptic",
                  impratio="10")
    default = ET.SubElement(ET.SubElement(root, "default"), "default", attrib={"class": "e2dr"})
    ET.SubElement(default, "joint", damping="0.2")
    ET.SubElement(default, "site", group="4", rgba="1 0.2 0.2 1")
    vis = ET.SubElement(default, "default", attrib={"class": "visual"})
    ET.SubElement(vis, "geom", group="2", contype="0", conaffinity="0", density="0",
                  material="shell")
    col = ET.SubElement(default, "default", attrib={"class": "collision"})
    ET.SubElement(col, "geom", group="3", contype="1", conaffinity="0", density="0",
                  friction="1.0 0.02 0.001", solref="0.004 1", rgba="0.4 0.6 0.9 0.3")
    sole = ET.SubElement(col, "default", attrib={"class": "sole"})
    ET.SubElement(sole, "geom", condim="4", priority="1", friction="1.0 0.02 0.001",
                  solref="0.004 1", solimp="0.95 0.99 0.001", rgba="0.2 0.2 0.2 0.5")
    asset = ET.SubElement(root, "asset")
    ET.SubElement(asset, "material", name="shell", rgba="0.82 0.83 0.86 1")
    ET.SubElement(asset, "material", name="dark", rgba="0.25 0.27 0.30 1")

    world = ET.SubElement(root, "worldbody")
    joints: list[tuple[str, str]] = []
    pelvis = add_body(world, "pelvis", (0, 0, 0), PELVIS, childclass="e2dr")
    ET.SubElement(pelvis, "freejoint", name="floating_base")
    geom(pelvis, "visual", type="box", size="0.09 0.14 0.07", pos="0 0 0.03", material="dark")
    geom(pelvis, "collision", type="box", size="0.09 0.14 0.07", pos="0 0 0.03")
    ET.SubElement(pelvis, "site", name="imu", pos="0 0 0.05", size="0.01")
    for side in SIDES:
        build_leg(pelvis, side, joints)
    tyaw = add_body(pelvis, "torso_yaw_link", (0, 0, WAIST_Z), TORSO_YAW)
    add_joint(tyaw, "torso_yaw", "torso_yaw", "z", 1.0)
    geom(tyaw, "visual", type="cylinder", size="0.07 0.04", material="dark")
    torso = add_body(tyaw, "torso", (0, 0, 0), TORSO)
    add_joint(torso, "torso_pitch", "torso_pitch", "y", 1.0)
    geom(torso, "visual", type="box", size="0.13 0.17 0.18", pos="-0.01 0 0.22")
    geom(torso, "collision", type="box", size="0.13 0.17 0.18", pos="-0.01 0 0.22")
    ET.SubElement(torso, "site", name="torso_back", pos="-0.14 0 0.22", size="0.01")
    joints.append(("torso_yaw", "torso_yaw"))
    joints.append(("torso_pitch", "torso_pitch"))
    head = add_body(torso, "head", (0, 0, NECK_Z), HEAD_SEG)
    add_joint(head, "head_pitch", "head_pitch", "y", 1.0)
    geom(head, "visual", type="cylinder", size="0.045 0.05", pos="0 0 -0.02", material="dark")
    half = [h / 2 for h in HEAD]
    geom(head, "visual", type="box", size=fmt(*half), pos=fmt(0.02, 0, HEAD_CZ))
    geom(head, "collision", type="box", size=fmt(*half), pos=fmt(0.02, 0, HEAD_CZ))
    geom(head, "visual", type="box", size="0.01 0.07 0.03", pos=fmt(0.12, 0, HEAD_CZ + 0.03),
         material="dark")
    joints.append(("head_pitch", "head_pitch"))
    for side in SIDES:
        build_arm(torso, side, joints)

    # The legs collide with each other (0.4.0): a crossover step must go around the
    # stance leg, not through it. Explicit pairs: the collision class otherwise meets
    # the floor only (contype 1, conaffinity 0).
    contact = ET.SubElement(root, "contact")
    for a, b in LEG_PAIRS:
        ET.SubElement(contact, "pair", geom1=f"left_{a}", geom2=f"right_{b}", condim="3",
                      friction=LEG_FRICTION)
    act = ET.SubElement(root, "actuator")
    for name, kind in joints:
        sv = SERVOS[kind]
        ET.SubElement(act, "position", name=name, joint=name, kp=fmt(sv.kp), kv=fmt(sv.kv),
                      forcerange=fmt(-sv.torque, sv.torque), inheritrange="1")
    sens = ET.SubElement(root, "sensor")
    ET.SubElement(sens, "framequat", name="imu_quat", objtype="site", objname="imu")
    ET.SubElement(sens, "gyro", name="imu_gyro", site="imu")
    ET.SubElement(sens, "accelerometer", name="imu_acc", site="imu")
    for side in SIDES:
        ET.SubElement(sens, "force", name=f"{side}_foot_force", site=f"{side}_ankle")
        ET.SubElement(sens, "torque", name=f"{side}_foot_torque", site=f"{side}_ankle")
    for name, _ in joints:
        ET.SubElement(sens, "jointpos", name=f"{name}_pos", joint=name)
    for name, _ in joints:
        ET.SubElement(sens, "jointvel", name=f"{name}_vel", joint=name)
    return root, joints


def leg_angles(dx: float, dz: float) -> tuple[float, float, float]:
    """Hip pitch, knee, ankle pitch [rad] putting the ankle at (-dx, -dz) from the hip.

    The foot stays flat (planar two-link inverse kinematics).
    """
    d2 = dx * dx + dz * dz
    knee = math.acos((d2 - THIGH**2 - SHANK**2) / (2 * THIGH * SHANK))
    hip = math.atan2(dx, dz) - math.atan2(SHANK * math.sin(knee), THIGH + SHANK * math.cos(knee))
    return hip, knee, -(hip + knee)


def head_top() -> float:
    """Height of the top of the head box above the pelvis origin, torso upright [m]."""
    return WAIST_Z + NECK_Z + HEAD_CZ + HEAD[2] / 2


def solve_home(root: ET.Element, joints: list[tuple[str, str]]) -> tuple[np.ndarray, np.ndarray]:
    """Qpos and ctrl of the home keyframe (see module docstring)."""
    model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    data = mujoco.MjData(model)
    z_pelvis = HEIGHT - head_top()
    names = [n for n, _ in joints]

    def pose(dx: float) -> np.ndarray:
        q = np.zeros(model.nq)
        q[:3] = (dx, 0.0, z_pelvis)
        q[3] = 1.0
        hip, knee, ankle = leg_angles(dx, z_pelvis - ANKLE_Z)
        for side, s in SIDES.items():
            for part, v in (("hip_pitch", hip), ("knee", knee), ("ankle_pitch", ankle),
                            ("shoulder_roll", s * HOME_ARM["shoulder_roll"]),
                            ("elbow_pitch", HOME_ARM["elbow_pitch"])):
                q[7 + names.index(f"{side}_{part}")] = v
        return q

    def com_x(dx: float) -> float:
        data.qpos[:] = pose(dx)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        return float(data.subtree_com[1, 0])

    lo, hi = -0.10, 0.10  # com_x is monotonic in the pelvis offset
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if com_x(mid) < 0.0 else (lo, mid)
    q = pose(0.5 * (lo + hi))
    return q, q[7:].copy()


def build() -> str:
    root, joints = build_tree()
    qpos, ctrl = solve_home(root, joints)
    kf = ET.SubElement(root, "keyframe")
    ET.SubElement(kf, "key", name="home", qpos=fmt(*qpos), ctrl=fmt(*ctrl))
    ET.indent(root, space="  ")
    header = ("<!-- E2-DR-class humanoid, 33 actuated DoF. Generated by make_e2dr.py; edit the\n"
              "     tables there and re-run it rather than editing this file. -->\n")
    return header + ET.tostring(root, encoding="unicode") + "\n"


def main() -> int:
    text = build()
    out = HERE / "e2dr.xml"
    if "--check" in sys.argv:
        return 0 if out.read_text() == text else 1
    out.write_text(text)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
