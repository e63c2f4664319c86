"""Why a run fell: what failed first, in time order.

For a fall, :func:`analyse` looks at the window from the start of the last push before
it (the run's start if none) to the fall, and names every cause that shows, by the
time it first showed:

* ``zmp_saturated``: the modified ZMP at the edge of its support (the virtual ZMP
  above ``saturation``): the feet cannot do what the stabilizer asks, and the
  rest goes to the desired model;
* ``dcm_error``: once no push acts, the true DCM more than ``dcm_error`` from the
  desired model's: the robot no longer follows its own plan (walking unpushed: at
  most 1.7 cm on the spot, 2.6 cm at 0.3 m/s; while a push acts, the gap is the push);
* ``qp_full_sole`` / ``qp_relaxed`` / ``qp_failed``: the first re-plan with no strict
  solution inside the soles less the robot's planning margin but one on the full soles
  (:mod:`pushsim.planner.planner`), with no strict solution at all (the relaxed
  fallback), or with none at all (the plan in force kept);
* ``qp_capped``: the first re-plan with a QP solve stopped at its iteration limit
  (``planner.SOLVE_ITERATIONS``; unsolved, so the fallbacks went on);
* ``landing_unreachable``: the planned landing of the foot in the air needs more
  than the leg has in the swing time left (peak speed or acceleration more than
  ``swing_margin`` above :class:`pushsim.sim.robot.swing.SwingLimits`: a landing on the edge
  of what the swing can reach is the planner using all of it, not past it), or lies
  beyond the step reach;
* ``ik_error``: the IK reference misses the desired CoM or a sole target by more
  than ``ik``;
* ``foot_tipping`` / ``foot_slipping`` / ``foot_spinning`` / ``foot_contact_lost``: a
  stance sole tilted more than ``tilt`` from the ground, slid more than ``slip`` or
  turned about the vertical by more than ``spin`` since its stance began (after
  ``settle``), or carries less than ``contact`` of the weight
  for ``contact_time`` (single support, but for its first and last ``settle``, when
  the weight is still going over; in double support both together);
* ``foot_lifted_loaded``: the gait clock lifted the swing foot while it still carried
  more than ``lifted_load`` of the weight (its load at the first tick of single
  support): the weight had not gone over to the stance foot, and it drops onto it
  (walking unpushed: at most 5.6 % at 0.3 m/s, 3.8 % on the spot);
* ``torque_limit``: an actuator at ``torque`` of its force limit or more, for
  ``torque_time`` or longer;
* ``dcm_outside_capture_region``: the true DCM left the capture region of the gait
  (:mod:`pushsim.sim.plants.health`) by more than ``capture``: from there no ZMP in the
  soles and no step in the planner's region can bring it back.

Each cause comes with the length of its first stretch and a sentence. Causes are
symptoms in a chain, not a verdict: the first is where to look first. The thresholds
are chosen above what unpushed walking shows (a test walks on the spot and at
0.3 m/s and finds none of them).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import numpy.typing as npt

from pushsim.sim.robot.swing import SwingLimits

if TYPE_CHECKING:
    from pushsim.sim.config.strategy import Strategy


class FallThresholds(NamedTuple):
    """When each cause counts (module docstring)."""

    saturation: float = 0.01  # [m] virtual ZMP (unpushed walking at 0.3 m/s: up to 4 mm)
    dcm_error: float = 0.05  # [m] true DCM against the desired model's
    ik: float = 0.01  # [m]
    tilt: float = math.radians(5.0)  # [rad]
    slip: float = 0.01  # [m]
    spin: float = math.radians(3.0)  # [rad] (walking unpushed, turning included: < 0.1°)
    settle: float = 0.05  # [s] into a stance before slip is measured
    contact: float = 0.05  # share of the weight
    contact_time: float = 0.01  # [s] a loss of contact shorter than this does not count
    lifted_load: float = 0.25  # share of the weight on a foot as it lifts off
    torque: float = 0.99  # share of the force limit
    torque_time: float = 0.01  # [s]
    capture: float = 0.002  # [m]
    reach_margin: float = 0.01  # [m] beyond the planner's max step reach
    # share over the swing's limits: the planner plans to the edge of the box the swing
    # can reach (planner/README.md), where the demand is the limit to the quintic's
    # numerics (walking at 0.3 m/s, pushed late in single support: 87.4x against 87.4)
    swing_margin: float = 0.02
    swing: SwingLimits = SwingLimits()


THRESHOLDS = FallThresholds()

CAUSES = ("zmp_saturated", "dcm_error", "qp_full_sole", "qp_relaxed", "qp_failed",
          "qp_capped", "landing_unreachable", "ik_error", "foot_tipping", "foot_slipping",
          "foot_spinning", "foot_contact_lost", "foot_lifted_loaded", "torque_limit",
          "dcm_outside_capture_region")
SIDES = ("left", "right")


def _first(t: np.ndarray, flag: npt.ArrayLike, min_len: float = 0.0) -> tuple[int, float] | None:
    """Start index and length [s] of the first stretch of True at least ``min_len`` long."""
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    f = np.concatenate([[False], np.asarray(flag, bool), [False]])
    starts = np.flatnonzero(f[1:] & ~f[:-1])
    ends = np.flatnonzero(~f[1:] & f[:-1])
    for i, j in zip(starts, ends, strict=True):
        if (j - i) * dt >= min_len - 1e-12:
            return int(i), (j - i) * dt
    return None


def _event(cause: str, t: float, duration: float | None, detail: str) -> dict:
    return {"cause": cause, "t": round(float(t), 4),
            "duration": None if duration is None else round(float(duration), 4),
            "detail": detail}


def events(result, scenario, t0: float, t1: float,
           thresholds: FallThresholds = THRESHOLDS, strategy: Strategy = "full") -> list[dict]:
    """Every cause of the module docstring that shows in [t0, t1], by its first time.

    ``strategy``: the run's, whose planner options (its step region) the run had.
    """
    from pushsim.planner.gait import LEFT, RIGHT
    from pushsim.sim.config.gait import options_of, timing_of
    from pushsim.sim.config.strategy import apply

    th = thresholds
    tr = result.trace
    inside = (tr.t >= t0 - 1e-9) & (tr.t <= t1 + 1e-9)
    t = tr.t[inside]
    out: list[dict] = []
    if len(t) == 0:
        return out
    virt = np.linalg.norm(tr.virt[inside], axis=1)
    hit = _first(t, virt > th.saturation)
    if hit is not None:
        i, dur = hit
        peak = virt[i:i + max(1, int(round(dur / (t[1] - t[0])))) if len(t) > 1 else 1].max()
        out.append(_event("zmp_saturated", t[i], dur,
                          f"modified ZMP saturated at the support's edge for {dur:.3f} s "
                          f"(virtual ZMP up to {1e3 * peak:.0f} mm)"))
    err = np.linalg.norm(tr.xi_act[inside] - tr.xi_des[inside], axis=1)
    pushed = np.zeros(len(t), bool)
    for p in scenario.push:
        pushed |= (t >= p.start - 1e-9) & (t < p.start + p.duration - 1e-9)
    hit = _first(t, (err > th.dcm_error) & ~pushed)
    if hit is not None:
        i, dur = hit
        out.append(_event("dcm_error", t[i], dur,
                          f"true DCM {1e3 * err[i]:.0f} mm from the desired model's (> "
                          f"{1e3 * th.dcm_error:.0f} mm): the robot no longer follows its plan"))
    for status, cause in (("full_sole", "qp_full_sole"), ("relaxed", "qp_relaxed"),
                          ("failed", "qp_failed")):
        rp = [r for r in tr.replans if t0 - 1e-9 <= r.t <= t1 + 1e-9 and r.status == status]
        if rp:
            n = sum(1 for r in tr.replans if t0 - 1e-9 <= r.t <= t1 + 1e-9)
            what = {"full_sole": "no strict plan inside the soles less the planning margin; "
                                 "one on the full soles",
                    "relaxed": "strict QP infeasible, cyclic criterion relaxed",
                    "failed": "no solution at all, plan in force kept"}[status]
            out.append(_event(cause, rp[0].t, None,
                              f"first {status.replace('_', '-')} re-plan ({what}); {len(rp)} "
                              f"of {n} re-plans "
                              "in the window"))
    capped = [r for r in tr.replans if t0 - 1e-9 <= r.t <= t1 + 1e-9 and r.capped]
    if capped:
        out.append(_event("qp_capped", capped[0].t, None,
                          f"first re-plan with a QP solve stopped at its iteration limit "
                          f"(unsolved, the fallbacks went on; re-plan {capped[0].status}); "
                          f"{len(capped)} such re-plans in the window"))
    wb = result.wholebody
    health = None if wb is None else wb.health
    if health is None or len(health.t) == 0:
        return sorted(out, key=lambda e: e["t"])
    sel = (health.t >= t0 - 1e-9) & (health.t <= t1 + 1e-9)
    ht = health.t[sel]
    if len(ht) == 0:
        return sorted(out, key=lambda e: e["t"])
    opts = options_of(apply(scenario, strategy)[0], 1.0)  # omega does not matter here
    timing = result.timing or timing_of(scenario)  # the clock as it ran
    # the swing
    sw = health.swing[sel]
    lim, over = th.swing, 1.0 + th.swing_margin
    with np.errstate(invalid="ignore"):
        bad = (sw[:, 0] > over * lim.max_speed) | (sw[:, 1] > over * lim.max_acc) | \
            (sw[:, 2] > opts.farthest() + th.reach_margin)
    hit = _first(ht, bad)
    if hit is not None:
        i, dur = hit
        speed, acc, reach = sw[i]
        why = []
        if speed > over * lim.max_speed:
            why.append(f"peak foot speed along x or y {speed:.1f} m/s > {lim.max_speed:g}")
        if acc > over * lim.max_acc:
            why.append(f"peak foot acceleration along x or y {acc:.1f} m/s² > {lim.max_acc:g}")
        if reach > opts.farthest() + th.reach_margin:
            why.append(f"{reach:.2f} m from the stance foot > reach {opts.farthest():.2f} m")
        out.append(_event("landing_unreachable", ht[i], dur,
                          "the planned landing needs more than the leg has: " + ", ".join(why)))
    # the IK
    ik = health.ik_error[sel]
    hit = _first(ht, np.nanmax(ik, axis=1) > th.ik)
    if hit is not None:
        i, dur = hit
        names = ("CoM", "left sole", "right sole")
        j = int(np.nanargmax(ik[i]))
        out.append(_event("ik_error", ht[i], dur,
                          f"IK reference misses its {names[j]} target by "
                          f"{1e3 * ik[i, j]:.0f} mm (> {1e3 * th.ik:.0f} mm)"))
    # the feet: which stand, and since when, from the gait clock
    phases = [timing.phase_at(float(tk)) for tk in ht]
    single = np.array([ph.kind == "ss" for ph in phases])
    stance = np.array([[ph.kind != "ss" or ph.stance == side for side in (LEFT, RIGHT)]
                       for ph in phases])
    # the first and last ``settle`` of single support: the weight still going over
    transfer = np.array([ph.kind == "ss" and min(tk - ph.t0, ph.t1 - tk) < th.settle
                         for ph, tk in zip(phases, ht, strict=True)])
    tilt = health.sole_tilt[sel]
    fz = health.force_z[sel]
    sole = health.sole[sel]
    flag = stance & (tilt > th.tilt)
    hit = _first(ht, flag.any(axis=1))
    if hit is not None:
        i, dur = hit
        j = int(np.argmax(np.where(flag[i], tilt[i], -1.0)))
        out.append(_event("foot_tipping", ht[i], dur,
                                  f"{SIDES[j]} stance sole tilted "
                                  f"{math.degrees(tilt[i, j]):.1f}° (> "
                                  f"{math.degrees(th.tilt):.0f}°): rolling on its edge"))
    drift = np.zeros((len(ht), 2))  # since ``settle`` into each stance stretch
    turn = np.zeros((len(ht), 2))
    yaw = health.sole_yaw[sel]
    for j in range(2):
        start, ref, ref_yaw = math.nan, None, 0.0
        for k in range(len(ht)):
            if not stance[k, j]:
                start, ref = math.nan, None
                continue
            if math.isnan(start):
                start = ht[k]
            if ht[k] - start < th.settle:
                continue
            if ref is None:
                ref, ref_yaw = sole[k, j, :2].copy(), float(yaw[k, j])
            drift[k, j] = float(np.linalg.norm(sole[k, j, :2] - ref))
            turn[k, j] = abs(math.remainder(float(yaw[k, j]) - ref_yaw, math.tau))
    hit = _first(ht, (drift > th.slip).any(axis=1))
    if hit is not None:
        i, dur = hit
        j = int(np.argmax(drift[i]))
        out.append(_event("foot_slipping", ht[i], dur,
                                  f"{SIDES[j]} stance sole slid {1e3 * drift[i, j]:.0f} mm "
                                  f"(> {1e3 * th.slip:.0f} mm)"))
    hit = _first(ht, (turn > th.spin).any(axis=1))
    if hit is not None:
        i, dur = hit
        j = int(np.argmax(turn[i]))
        out.append(_event("foot_spinning", ht[i], dur,
                          f"{SIDES[j]} stance sole turned {math.degrees(turn[i, j]):.1f}° "
                          f"about the vertical (> {math.degrees(th.spin):.0f}°): spinning "
                          "on the floor"))
    weight = health.weight or 1.0
    sidx = np.where(stance[:, 0] & single, 0, 1)
    load = np.where(single, fz[np.arange(len(ht)), sidx], np.nansum(fz, axis=1))
    hit = _first(ht, (load < th.contact * weight) & ~transfer, th.contact_time)
    if hit is not None:
        i, dur = hit
        who = f"{SIDES[sidx[i]]} stance foot" if single[i] else "both feet"
        out.append(_event("foot_contact_lost", ht[i], dur,
                                  f"{who} carrying {load[i]:.0f} N (< "
                                  f"{100 * th.contact:.0f} % of the weight)"))
    for k in (k for k in range(1, len(ht)) if single[k] and not single[k - 1]):
        j = 1 if phases[k].stance == LEFT else 0  # the foot that lifts
        if fz[k, j] > th.lifted_load * weight:
            out.append(_event("foot_lifted_loaded", ht[k], None,
                              f"{SIDES[j]} foot lifted off carrying {fz[k, j]:.0f} N "
                              f"({100 * fz[k, j] / weight:.0f} % of the weight; > "
                              f"{100 * th.lifted_load:.0f} %): the weight had not gone over "
                              "to the stance foot"))
            break
    # the actuators
    share = health.torque_share[sel]
    hit = _first(ht, share >= th.torque, th.torque_time)
    if hit is not None:
        i, dur = hit
        name = health.actuators[health.torque_actuator[sel][i]] if health.actuators else "?"
        out.append(_event("torque_limit", ht[i], dur,
                          f"{name} at {100 * share[i]:.0f} % of its force limit"))
    # the DCM
    cap = health.capture
    cap = cap[(cap[:, 0] >= t0 - 1e-9) & (cap[:, 0] <= t1 + 1e-9)] if len(cap) else cap
    if len(cap):
        idx = np.flatnonzero(cap[:, 1] > th.capture)
        if idx.size:
            i = int(idx[0])
            out.append(_event("dcm_outside_capture_region", cap[i, 0], None,
                              f"true DCM {1e3 * cap[i, 1]:.0f} mm outside the capture region "
                              "(no ZMP in the soles and no step in the planner's region "
                              "brings it back)"))
    return sorted(out, key=lambda e: e["t"])


def analyse(result, scenario, thresholds: FallThresholds = THRESHOLDS,
            strategy: Strategy = "full") -> dict | None:
    """The fall analysis (module docstring) of a run that fell; None if it did not.

    ``strategy``: the run's (:mod:`pushsim.sim.config.strategy`).
    """
    if not result.fell or result.fall_time is None:
        return None
    tf = float(result.fall_time)
    before = [p for p in scenario.push if p.start <= tf + 1e-9]
    t0 = max((p.start for p in before), default=0.0)
    found = events(result, scenario, t0, tf, thresholds, strategy)
    return {"window": [round(t0, 4), round(tf, 4)],
            "since": "the last push" if before else "the start",
            "first": found[0]["cause"] if found else None,
            "events": found,
            "fall": {"t": round(tf, 4), "reason": result.fall_reason}}


def why_lines(analysis: dict | None) -> list[str]:
    """The "why it fell" block as lines (empty when the run did not fall)."""
    if not analysis:
        return []
    t0, tf = analysis["window"]
    lines = [f"why it fell (from {analysis['since']} at {t0:.3f} s, in time order):"]
    for e in analysis["events"]:
        dur = f" for {e['duration']:.3f} s" if e["duration"] else ""
        lines.append(f"  {e['t'] - t0:+.3f} s  {e['cause']}{dur}: {e['detail']}")
    lines.append(f"  {tf - t0:+.3f} s  fell: {analysis['fall']['reason']}")
    return lines
