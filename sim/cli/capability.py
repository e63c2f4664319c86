"""``pushsim capability``: bisect the largest survivable push at the start of single support."""

from __future__ import annotations

import argparse
import json
import math
from typing import cast

from pushsim.sim.cli.common import (
    EXIT_OK,
    TOL_BOUNDS,
    bounded,
    console,
    err,
    output_file,
    parse_direction,
    robot_option,
    write_file,
)
from pushsim.sim.config import bounds
from pushsim.sim.config.strategy import STRATEGIES, Strategy
from pushsim.sim.robot.model import MASS


def cmd_capability(args: argparse.Namespace) -> int:
    """Bisect the largest survivable push at the start of single support (or its regimes)."""
    from pushsim.planner.limits import push_factor
    from pushsim.sim.experiments.capability import capability, regimes

    direction = parse_direction(args.direction)
    json_path = output_file(args.json)
    bounded("--tol", args.tol, *TOL_BOUNDS)
    low = math.ceil(math.pi * bounds.MAX_IMPULSE / (2.0 * bounds.PUSH_DURATION[1]))
    bounded("--peak", args.peak, low, bounds.MAX_PEAK_FORCE, "[N]", "a scenario's largest "
            "impulse fits in its longest push, up to its bound on the peak (sim/config/bounds.py)")
    if args.regimes:
        reg = regimes(args.model, direction, progress=lambda j, r: err.print(
            f"  probe {j:7.2f} N·s: {r}"), peak=args.peak, robot=args.robot or "ideal",
            profile=args.profile)
        m = MASS
        console.print(f"none -> zmp between {reg.zmp[0]:.2f} and {reg.zmp[1]:.2f} N·s (Δv "
                      f"{reg.zmp[1] / m:.3f} m/s); zmp -> footstep between {reg.footstep[0]:.2f} "
                      f"and {reg.footstep[1]:.2f} N·s (Δv {reg.footstep[1] / m:.3f} m/s)")
        if json_path is not None:
            write_file(json_path, json.dumps(
                {"model": args.model, "peak_force": args.peak, "direction": list(direction),
                 "none_to_zmp": list(reg.zmp),
                 "zmp_to_footstep": list(reg.footstep), "probes": reg.probes}, indent=2) + "\n")
        return EXIT_OK
    # argparse's choices checked the name
    strategy = cast(Strategy, "zmp" if args.no_footsteps else args.strategy)
    cap = capability(args.model, direction, strategy, args.tol,
                     progress=lambda j, ok: err.print(
                         f"  probe {j:7.2f} N·s: {'survived' if ok else 'fell'}"),
                     peak=args.peak, robot=args.robot or "ideal", profile=args.profile)
    # the 50 ms profile's impulse factor; a --peak push's length varies with its impulse
    factor = push_factor(0.05, math.sqrt(9.81 / 0.871), args.profile) \
        if args.peak is None else None
    lim = cap.limits
    result = {
        "model": args.model, "strategy": strategy, "robot": args.robot or "ideal",
        "footstep_optimization": strategy == "full",
        "direction": list(direction), "peak_force": args.peak, "profile": args.profile,
        "survived_impulse": round(cap.survived, 3),
        "failed_impulse": round(cap.failed, 3),
        "survived_delta_v": round(cap.survived / cap.mass, 4),
        "probes": cap.probes,
        "lip_limits_kick": {"no_step": round(lim.no_step, 2), "one_step": round(lim.one_step, 2),
                            "steps": round(lim.steps, 2)},
    }
    if factor is not None:
        result[f"lip_limits_50ms_{args.profile}"] = {
            k: round(v / factor, 2) for k, v in zip(("no_step", "one_step", "steps"), lim,
                                                    strict=True)}
    console.print(f"largest push survived: {cap.survived:.2f} N·s (Δv {cap.survived / cap.mass:.3f}"
                  f" m/s); fell at {cap.failed:.2f} N·s. LIP bounds of this direction for a "
                  f"kick: footholds as planned {lim.no_step:.1f}, the next landing moved "
                  f"{lim.one_step:.1f}, every landing moved {lim.steps:.1f} N·s" +
                  ("" if factor is None else f" (x{1 / factor:.3f} for a 50 ms "
                   f"{args.profile.replace('_', '-')} push)"))
    if json_path is not None:
        write_file(json_path, json.dumps(result, indent=2) + "\n")
    return EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``capability`` subcommand's options."""
    p = sub.add_parser("capability", help="bisect the largest survivable push at the start "
                       "of single support")
    p.add_argument("--model", choices=("mujoco", "lip"), default="lip",
                   help="the two-LIP model (default; seconds) or the whole-body robot")
    p.add_argument("--no-footsteps", action="store_true",
                   help="ZMP re-planning only (same as --strategy zmp)")
    p.add_argument("--strategy", choices=STRATEGIES, default="full",
                   help="full (the paper), zmp (footstep optimization off), stabilizer "
                   "(no re-planning), hip (full plus the upper body's angular momentum), "
                   "timing (hip plus step timing) or timing+crossover (timing plus "
                   "crossover steps)")
    p.add_argument("--direction", default="forward",
                   help="push direction: forward, backward, left, right (world axes; the "
                   "push comes while the left foot swings) or x,y,z (write --direction=-1,0,0 "
                   "for a vector starting with a minus)")
    p.add_argument("--tol", type=float, default=0.5, help="bracket width [N*s]")
    p.add_argument("--regimes", action="store_true",
                   help="bisect the response thresholds (none/zmp/footstep) instead")
    p.add_argument("--peak", type=float, default=None, metavar="N",
                   help="half-sine pushes with this peak force [N], as long as the impulse "
                   "needs (rigid-bar pushes); default: 50 ms long")
    p.add_argument("--profile", choices=("half_sine", "constant"), default="half_sine",
                   help="the push's profile over its 50 ms (default the half sine); constant "
                        "as IHMC's push tests apply it")
    p.add_argument("--json", metavar="PATH", help="also write the result as JSON")
    robot_option(p)
    p.set_defaults(func=cmd_capability)
