"""Swing-foot levelling: the foot in the air lands flat and where planned, however the robot leans.

The IK computes the legs for an upright reference body. A push on the torso leans the
real robot (servo deflection under load plus the stance foot rolling on its edge):
walking on the spot, 32 N·s forward in the middle of single support pitched the
pelvis 2.7° within 0.15 s and 5° later. The swing leg leans with it, so its foot
reached the ground toe first, tilted 3°, 50 ms early and still moving forward at
1 m/s: a 2100 N impact that launched the robot off both feet for 80 ms, and it fell.

The measured lean is the tilt ``R_e`` of the pelvis's IMU attitude against the IK
reference's (yaw left out: heading is the feet's business). The body carries the
swing foot through it, pivoting about the stance sole, so the IK's swing target is
the planned pose turned back by ``R_e^T`` about the stance sole: once the lean acts
on it, the foot is where the plan wants it and flat on the world's floor (its yaw
unchanged). The stance foot is left to the ankle damping control.
"""

from __future__ import annotations

import math

import numpy as np


def _rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` [rad] about the unit ``axis``."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def lean(measured: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """The tilt part of ``measured @ reference.T`` (no yaw), as a rotation matrix.

    The smallest rotation that takes the vertical where the measured attitude has it.
    """
    up = (measured @ reference.T)[:, 2]
    axis = np.array([-up[1], up[0], 0.0])  # z x up
    s = math.sqrt(up[0] * up[0] + up[1] * up[1])  # np.linalg.norm(axis), to the bit
    if s < 1e-12:
        return np.eye(3)
    return _rodrigues(axis / s, math.atan2(s, float(up[2])))


def rpy_of(rot: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) [rad] of ``rot = Rz(yaw) Ry(pitch) Rx(roll)``."""
    pitch = math.asin(max(-1.0, min(1.0, -float(rot[2, 0]))))
    return (math.atan2(float(rot[2, 1]), float(rot[2, 2])), pitch,
            math.atan2(float(rot[1, 0]), float(rot[0, 0])))


def level_swing(measured: np.ndarray, reference: np.ndarray, pivot: np.ndarray,
                pos: np.ndarray, yaw: float) -> tuple[np.ndarray, float, float, float]:
    """The swing sole's IK target (xyz, yaw, roll, pitch) for the planned flat pose (pos, yaw).

    ``measured`` / ``reference``: the pelvis's attitude as the IMU sees it and in the IK
    reference (3x3); ``pivot``: the stance sole's point [m] (module docstring).
    """
    back = lean(measured, reference).T
    c, s = math.cos(yaw), math.sin(yaw)
    roll, pitch, new_yaw = rpy_of(back @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]))
    pivot = np.asarray(pivot, float)
    return pivot + back @ (np.asarray(pos, float) - pivot), new_yaw, roll, pitch


LEVEL_IN = 0.25  # fraction of single support over which the swing foot is levelled in


def smoothstep(s: float) -> float:
    """0 below 0, 1 above 1, C1 in between (3 s² - 2 s³)."""
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def level_in(t: float, t0: float, t1: float, pos: np.ndarray, yaw: float, tilt: np.ndarray,
             levelled: tuple[np.ndarray, float, float, float]
             ) -> tuple[np.ndarray, float, np.ndarray]:
    """The swing target blended from lift-off's into the levelled pose over ``LEVEL_IN``.

    From lift-off (the foot as the stance left it: planned pose ``pos``, ``yaw``, the
    ankle control's ``tilt`` (roll, pitch) [rad]) into :func:`level_swing`'s
    ``levelled`` (xyz, yaw, roll, pitch) over the first ``LEVEL_IN`` of the swing
    ``[t0, t1]`` [s], by :func:`smoothstep`; the foot then lands as levelled, and the
    ankle control and the height go on from there, with no jump at either end. The yaw
    is blended across +-pi. Returns the target's (xyz, yaw, tilt).
    """
    lpos, lyaw, lroll, lpitch = levelled
    w = smoothstep((t - t0) / (LEVEL_IN * (t1 - t0)))
    turn = math.remainder(lyaw - yaw, math.tau)
    return pos + w * (lpos - pos), yaw + w * turn, (1.0 - w) * tilt + w * np.array(
        [lroll, lpitch])
