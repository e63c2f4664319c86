"""Whole-body IK (mink): the desired model's CoM, upright pelvis and torso, both feet, posture.

The IK integrates its own configuration from the previous *desired* configuration (the
architecture page, "How position-controlled humanoids walk"): the floating base it
outputs is the reference motion, never the measured one, so no unintended feedback loop
closes through it. Joint targets for the position servos are its hinge angles.

Tasks and what their weights trade (mink costs are per unit of task error):

* feet, position 200 /m and orientation 50 /rad: the feet are where the plan and
  the foot controller put them, to the millimetre;
* CoM 100 /m in x and y (the desired LIP), ``com_height_cost`` /m in z (constant
  height; 20, and 1000 with the strategies ``all`` and ``capture``: at 20 the IK lifts
  the whole body to follow a swing sole faster than the leg, a vault the stance leg then
  makes real; at 1000 the sole lags instead);
* pelvis and torso orientation 10 /rad: upright, yaw between the feet;
* posture 0.1 /rad (arms, head, grippers and, weakly, everything else at home);
* with ``yaw_momentum`` (the controller's ``WholeBodyParams.yaw_momentum``, 3), the
  reference's centroidal yaw momentum toward zero (MuJoCo's ``mj_angmomMat`` of the base
  body, its z row): the upper body turns against a fast swing instead of the stance sole
  holding the swing's yaw reaction against the floor's torsional friction (a test: a
  swing 0.25 m back and out in 0.2 s, peak |L_z| 2.39 -> 0.54 N·m·s at 3).

Limits: the joint ranges and 8 rad/s per joint; with ``knees_apart`` (crossover steps
on) also the legs' collision geoms (thighs, shanks, soles) kept ``LEG_GAP`` apart, left
against right (mink's collision avoidance, a velocity bound on their distance), so that
a crossing leg goes around the stance leg. The robot model makes the legs collide
(models/e2dr, 0.4.0) whatever the IK does; this keeps the reference from asking for it.

After each solve, ``angular_momentum`` is the reference motion's centroidal angular
momentum (what the desired model and the planner are told of the legs' swing,
pushsim.sim.robot.controller).
"""

from __future__ import annotations

import ctypes
import math
from typing import Any

import daqp
import mink
import mujoco
import numpy as np

from pushsim.sim.robot.conventions import norm as _norm
from pushsim.sim.robot.model import HOME_KEY, load_model
from pushsim.sim.robot.realism import scale_masses

_lie: Any  # mink's compiled SE(3) operations (its wheels carry them; else mink's own path)
try:
    from mink.lie import _lie_ops_c as _lie
except ImportError:  # pragma: no cover
    _lie = None

DT_IK = 0.002  # [s] 500 Hz
LEG_GAP = 0.02  # [m] least distance the reference keeps between the legs (knees_apart)
LEG_DETECT = 0.08  # [m] distance within which the legs' distance is bounded
IK_DAMPING = 1e-3  # Levenberg-Marquardt damping of the IK QP (all dofs)
MAX_JOINT_SPEED = 8.0  # [rad/s] joint velocity limit of the reference (drives of this class)


_ORIGIN = (0.0, 0.0, 0.0)
_JAC = {"site": mujoco.mj_jacSite, "body": mujoco.mj_jacBody}
_POSE = {"site": ("site_xpos", "site_xmat"), "body": ("xpos", "xmat")}


def _axis_quat(i: int, angle: float) -> tuple[float, float, float, float]:
    """The quaternion of a rotation by ``angle`` about axis i, as mink's SO3.exp makes it.

    MuJoCo's ``mju_normalize3`` of ``angle`` times the axis, then ``mju_axisAngle2Quat``
    by the norm, step by step in Python floats (the same operations, so the same bits).
    """
    axis = [angle * 0.0, angle * 0.0, angle * 0.0]  # (signed zeros, as numpy's product)
    axis[i] = angle * 1.0
    norm = math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    if norm < mujoco.mjMINVAL:
        axis = [1.0, 0.0, 0.0]
    else:
        inv = 1.0 / norm
        axis = [axis[0] * inv, axis[1] * inv, axis[2] * inv]
    if norm == 0.0:
        return 1.0, 0.0, 0.0, 0.0
    s = math.sin(norm * 0.5)
    return math.cos(norm * 0.5), axis[0] * s, axis[1] * s, axis[2] * s


def _mul_quat(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    """``mju_mulQuat`` in Python floats (the same products and sums in the same order)."""
    return (a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0])


def _wxyz_xyz(pos, yaw: float, roll: float = 0.0, pitch: float = 0.0
              ) -> tuple[float, ...]:
    """The pose Rz(yaw) Ry(pitch) Rx(roll) at ``pos`` as mink's wxyz_xyz (:func:`_se3`)."""
    return (*_mul_quat(_mul_quat(_axis_quat(2, yaw), _axis_quat(1, pitch)),
                       _axis_quat(0, roll)), pos[0], pos[1], pos[2])


def _se3(pos: np.ndarray, yaw: float, roll: float = 0.0, pitch: float = 0.0) -> mink.SE3:
    """The pose Rz(yaw) Ry(pitch) Rx(roll) at ``pos``: mink's from_rpy_radians, to the bit.

    Three axis-angle quaternions and two products, as mink's SO3 objects make them with
    MuJoCo's calls, in Python floats (a test holds them to mink's over 2000 poses): 10
    instead of 22 us a pose here (69 us through mink), three poses a tick.
    """
    return mink.SE3(wxyz_xyz=np.array(_wxyz_xyz(pos, yaw, roll, pitch)))


def _retarget(task: mink.FrameTask, pose: tuple[float, ...]) -> None:
    """``task.set_target`` of the pose ``pose`` (wxyz_xyz).

    Written into the task's own target once it has one (set_target copies a new SE3
    each time).
    """
    target = task.transform_target_to_world
    if target is None:
        task.set_target(mink.SE3(wxyz_xyz=np.array(pose)))
    else:
        target.wxyz_xyz[:] = pose


class WholeBodyIK:
    """mink IK on the robot model (no floor), one solve per control tick."""

    def __init__(self, solver: str = "daqp", knees_apart: bool = False,
                 mass_factors: dict[str, float] | None = None, yaw_momentum: float = 0.0,
                 com_height_cost: float = 20.0):
        if yaw_momentum > 0.0 and (solver != "daqp" or _lie is None):  # mink has no such task
            raise ValueError(f"yaw_momentum is a row of the lean DAQP path's objective; solver "
                             f"{solver!r} goes through mink.solve_ik, without it")
        self.model = load_model(scene=False)
        if mass_factors is not None:  # the controller's model of the robot, not the true one
            scale_masses(self.model, mass_factors)
        self.cfg = mink.Configuration(self.model)
        self.cfg.update_from_keyframe(HOME_KEY)
        self.solver = solver
        self.feet = {s: mink.FrameTask(f"{s}_sole_site", "site", position_cost=200.0,
                                       orientation_cost=50.0, lm_damping=1.0)
                     for s in ("left", "right")}
        self.com = mink.ComTask(cost=np.array([100.0, 100.0, com_height_cost]))
        self.pelvis = mink.FrameTask("pelvis", "body", position_cost=0.0, orientation_cost=10.0)
        self.torso = mink.FrameTask("torso", "body", position_cost=0.0, orientation_cost=10.0)
        self.posture = mink.PostureTask(self.model, cost=0.1)
        self.posture.set_target_from_configuration(self.cfg)
        self.tasks = [*self.feet.values(), self.com, self.pelvis, self.torso, self.posture]
        speeds = {self.model.joint(j).name: MAX_JOINT_SPEED for j in range(1, self.model.njnt)}
        self._joint_limit = mink.ConfigurationLimit(self.model)
        self._speed_limit = mink.VelocityLimit(self.model, speeds)
        self.limits: list[mink.Limit] = [self._joint_limit, self._speed_limit]
        self._limited = (_run(self._joint_limit.indices), _run(self._speed_limit.indices))
        if knees_apart:
            self.limits.append(self._legs_apart())
        data = self.cfg.data
        self.com_height = float(data.subtree_com[1][2])
        self._sites = {s: self.model.site(f"{s}_sole_site").id for s in ("left", "right")}
        # after each solve: how far the reference misses its targets [m] (CoM in x, y;
        # each sole's position), the IK's own tracking error
        self.errors = {"com": 0.0, "left": 0.0, "right": 0.0}
        self.mass = float(self.model.body_subtreemass[1])
        # the lean objective's frames, rows and scratch (_objective); the data's arrays
        # are fetched per call, never kept (a deep copy of the IK would keep stale ones)
        m = self.model
        self._frames = [(task, self.cfg._resolve_frame_id(task.frame_name, task.frame_type),
                         _JAC[task.frame_type], *_POSE[task.frame_type])
                        for task in (*self.feet.values(), self.pelvis, self.torso)]
        # the reference's centroidal yaw momentum, kept small at this cost [per N·m·s·s]
        # (0: no such row; the objective is then mink's to the bit)
        self.yaw_momentum = yaw_momentum
        self._angmom = np.zeros((3, m.nv))
        n_rows = 6 * len(self._frames) + 3 + m.nv + (1 if yaw_momentum > 0.0 else 0)
        self._w, self._e = np.zeros((n_rows, m.nv)), np.zeros(n_rows)
        # the frames' Jacobians, adjoints, log Jacobians and errors, one slice per frame,
        # so that the two products of each frame's rows are two stacked products of all
        # (numpy's matmul calls the same product for each slice: the same bits); their
        # costs, gains and damping are the tasks' (fixed at construction)
        nf = len(self._frames)
        self._jac = np.empty((nf, 6, m.nv))
        self._adj, self._jlog = np.empty((nf, 6, 6)), np.empty((nf, 6, 6))
        self._err = np.empty((nf, 6))
        frame_tasks = [f[0] for f in self._frames]
        self._cost = np.array([t.cost for t in frame_tasks])
        self._gain = np.array([[t.gain] for t in frame_tasks])
        self._lm = [t.lm_damping for t in frame_tasks]
        self._com_jac = np.empty((3, m.nv))
        self._posture_err = np.empty(m.nv)
        # the free joint's velocity dofs, which the posture task leaves alone (as mink's own
        # PostureTask does: it zeroes its error there)
        free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        self._free_dofs = np.array([m.jnt_dofadr[j] + i for j in free for i in range(6)], int)
        self._posture_jac = np.eye(m.nv)
        self._posture_jac[:, self._free_dofs] = 0.0
        self._posture_rows = self.posture.cost[:, None] * self._posture_jac  # (_rows's)
        self._up, self._down = np.empty(m.nv), np.empty(m.nv)
        self._no_rows = np.zeros((0, m.nv))
        self._sense = np.zeros(m.nv, dtype=ctypes.c_int)  # all inequalities, none active
        self.angular_momentum = np.zeros(3)  # of the reference motion about its CoM [N·m·s]

    def _legs_apart(self) -> mink.CollisionAvoidanceLimit:
        """The limit keeping the left leg's collision geoms LEG_GAP from the right's.

        The geoms are those of the model's explicit left-right contact pairs (0.4.0).

        The model's collision geoms meet the floor only (contype 1, conaffinity 0; the legs'
        contacts are explicit pairs), which mink's pair filter reads as "never collide":
        in this IK's own model (it has no floor and is never simulated) the legs' geoms
        are given conaffinity 1.
        """
        m = self.model  # the legs' geoms: those of the model's explicit contact pairs
        left = sorted({int(g) for g in m.pair_geom1})
        right = sorted({int(g) for g in m.pair_geom2})
        m.geom_conaffinity[left + right] = 1
        return mink.CollisionAvoidanceLimit(m, [(left, right)],
                                            minimum_distance_from_collisions=LEG_GAP,
                                            collision_detection_distance=LEG_DETECT)

    def com_position(self) -> np.ndarray:
        """CoM of the IK's reference configuration [m], (3,)."""
        return self.cfg.data.subtree_com[1].copy()

    def solve(self, com_xy: np.ndarray, feet: dict[str, tuple[np.ndarray, float, float, float]],
              yaw: float, dt: float = DT_IK, trunk: tuple[float, float] | None = None
              ) -> np.ndarray:
        """One IK step; ``feet[side] = (xyz of the sole point, yaw, roll, pitch)``. Returns q.

        ``trunk``: (roll, pitch) [rad] turn of the upper body from upright about the
        heading's axes (the hip strategy, :mod:`pushsim.stabilizer.hip`): the pelvis
        and the torso roll, the torso pitches. None: both upright.
        """
        for side, (pos, f_yaw, roll, pitch) in feet.items():
            _retarget(self.feet[side], _wxyz_xyz(pos, f_yaw, roll, pitch))
        self.com.set_target(np.array([com_xy[0], com_xy[1], self.com_height]))
        if trunk is None:
            upright = _wxyz_xyz(_ORIGIN, yaw)
            _retarget(self.pelvis, upright)
            _retarget(self.torso, upright)
        else:
            _retarget(self.pelvis, _wxyz_xyz(_ORIGIN, yaw, trunk[0]))
            _retarget(self.torso, _wxyz_xyz(_ORIGIN, yaw, trunk[0], trunk[1]))
        vel = self._solve_ik(dt)
        self.cfg.integrate_inplace(vel, dt)
        data = self.cfg.data
        data.qvel[:] = vel  # the reference's centroidal angular momentum (MuJoCo's subtree
        mujoco.mj_comVel(self.model, data)  # of the base body = about the whole CoM)
        mujoco.mj_subtreeVel(self.model, data)
        self.angular_momentum = data.subtree_angmom[1].copy()
        self.errors = {"com": float(np.hypot(*(data.subtree_com[1][:2] - com_xy[:2]))),
                       **{side: _norm(data.site_xpos[self._sites[side]] - pos)
                          for side, (pos, *_r) in feet.items()}}
        return self.cfg.q.copy()

    def _solve_ik(self, dt: float) -> np.ndarray:
        """mink.solve_ik's velocity: mink's QP objective, the joint limits as DAQP's bounds.

        The objective is mink's, built by :meth:`_objective` with the same operations in
        the same order (so the same H and c, to the bit). The configuration and velocity
        limits are mink's too, but as what they are, one box per joint
        (:meth:`_bounds`), where ``mink.build_ik`` gives DAQP 4 rows of 39 per joint; the
        optimum is the same, to the solver's precision (a test holds the joint targets
        within 1e-9 of ``mink.solve_ik``'s). The legs' collision limit, when on, is
        mink's own rows. Other solvers go through ``mink.solve_ik``.
        """
        if self.solver != "daqp" or _lie is None:
            return mink.solve_ik(self.cfg, self.tasks, dt, self.solver, damping=IK_DAMPING,
                                 limits=self.limits)
        H, c = self._objective()
        lo, hi = self._bounds(dt)
        found = (lim.compute_qp_inequalities(self.cfg, dt) for lim in self.limits[2:])
        rows = [(r.G, r.h) for r in found if r.G is not None and r.h is not None]  # active
        if rows:
            a = np.vstack([g for g, _ in rows])
            hi = np.concatenate([hi, *(h for _, h in rows)])
            lo = np.concatenate([lo, np.full(a.shape[0], -1e30)])
            sense = np.zeros(hi.size, dtype=ctypes.c_int)
        else:
            a, sense = self._no_rows, self._sense
        x, _obj, flag, _info = daqp.solve(H, c, a, hi, lo, sense)
        if flag <= 0:
            raise mink.NoSolutionFound("daqp")
        return x / dt

    def _objective(self) -> tuple[np.ndarray, np.ndarray]:
        """The IK objective (H, c), as mink.solve_ik's _compute_qp_objective makes it.

        Over these FrameTask, ComTask and PostureTask residuals, with IK_DAMPING. Each
        task's cost-weighted Jacobian and error go into preallocated rows, with mink's own
        native SE(3) operations, in mink's order.
        """
        m, d, w, e = self.model, self.cfg.data, self._w, self._e
        jac, adj, jlog, err6 = self._jac, self._adj, self._jlog, self._err
        for i, (task, fid, jac_fn, pos, mat) in enumerate(self._frames):
            xmat = getattr(d, mat)[fid]
            frame = _lie.xmat_xpos_to_wxyz_xyz(xmat, getattr(d, pos)[fid])
            pose = task.transform_target_to_world
            assert pose is not None  # solve() sets every target first
            target = pose.wxyz_xyz
            jac_fn(m, d, jac[i, :3], jac[i, 3:], fid)
            adj[i] = _lie.se3_rotation_adjoint_from_xmat(xmat)
            jlog[i] = -_lie.se3_jlog(_lie.se3_inverse_multiply(target, frame))
            err6[i] = _lie.se3_rminus(target, frame)
        rows = self._cost[:, :, None] * (jlog @ (adj @ jac))  # Task._weighted_residual's
        we = self._cost * (-self._gain * err6)
        nf, feet = len(self._frames), len(self.feet)  # the feet, the CoM, pelvis and torso
        mu = 0.0
        for i in range(feet):
            mu = mu + self._lm[i] * float(we[i] @ we[i])
        r = 6 * feet
        w[:r], e[:r] = rows[:feet].reshape(r, m.nv), we[:feet].reshape(r)
        mujoco.mj_jacSubtreeCom(m, d, self._com_jac, 1)
        r, mu = _rows(self.com, d.subtree_com[1] - self.com.target_com, self._com_jac, r,
                      w, e, mu)
        for i in range(feet, nf):
            mu = mu + self._lm[i] * float(we[i] @ we[i])
        w[r:r + 6 * (nf - feet)] = rows[feet:].reshape(-1, m.nv)
        e[r:r + 6 * (nf - feet)] = we[feet:].reshape(-1)
        r += 6 * (nf - feet)
        post, err = self.posture, self._posture_err
        mujoco.mj_differentiatePos(m, err, 1.0, post.target_q, self.cfg.q)
        err[self._free_dofs] = 0.0
        we_post = post.cost * (-post.gain * err)  # its rows' Jacobian: constant (init)
        w[r:r + m.nv] = self._posture_rows
        e[r:r + m.nv] = we_post
        mu = mu + post.lm_damping * float(we_post @ we_post)
        r += m.nv
        if self.yaw_momentum > 0.0:  # L_z dt = A_z x of the step x: asked to be zero
            mujoco.mj_angmomMat(m, d, self._angmom, 1)
            w[r] = self.yaw_momentum * self._angmom[2]
            e[r] = 0.0
        H = w.T @ w
        c = -(e @ w)
        H.flat[:: m.nv + 1] += IK_DAMPING + mu
        return H, c

    def _bounds(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Per-dof bounds of the step (lower, upper); the base is free.

        mink's ConfigurationLimit (its gain of the way to each joint limit) and
        VelocityLimit (MAX_JOINT_SPEED), met.
        """
        m, q, pos, vel = self.model, self.cfg.q, self._joint_limit, self._speed_limit
        up, down = self._up, self._down
        mujoco.mj_differentiatePos(m, up, 1.0, q, pos.upper)
        mujoco.mj_differentiatePos(m, down, 1.0, pos.lower, q)
        hi, lo = np.full(m.nv, 1e30), np.full(m.nv, -1e30)
        at, speed = self._limited  # the limits' dofs, as slices where they are a run
        hi[at] = pos.gain * up[at]
        lo[at] = -(pos.gain * down[at])
        hi[speed] = np.minimum(hi[speed], dt * vel.limit)
        lo[speed] = np.maximum(lo[speed], -(dt * vel.limit))
        return lo, hi

    def joint_targets(self) -> np.ndarray:
        """Hinge angles [rad] in actuator order (the model's joint order)."""
        return self.cfg.q[7:].copy()


def _run(indices: np.ndarray) -> slice | np.ndarray:
    """``indices`` as a slice when they are consecutive (the same elements, indexed faster)."""
    idx = np.asarray(indices)
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx


def _rows(task: mink.Task, error: np.ndarray, jac: np.ndarray, r: int, w: np.ndarray,
          e: np.ndarray, mu: float) -> tuple[int, float]:
    """A task's weighted rows into w, e from row r: (the next row, mu plus the task's term).

    mink's Task._weighted_residual; mu sums the Levenberg-Marquardt terms as mink sums them.
    """
    k = error.shape[0]
    we = task.cost * (-task.gain * error)
    w[r:r + k] = task.cost[:, None] * jac
    e[r:r + k] = we
    return r + k, mu + task.lm_damping * float(we @ we)
