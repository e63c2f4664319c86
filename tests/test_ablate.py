"""Ablations: strategies switch off what they say, and `pushsim ablate` checks its table."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from pushsim.sim.cli import main
from pushsim.sim.config.resources import SCENARIO_DIR
from pushsim.sim.config.scenario import load_scenario
from pushsim.sim.config.strategy import apply
from pushsim.sim.experiments.ablate import AFTER, Outcome, check, one_push
from pushsim.sim.experiments.capability import base_scenario
from pushsim.sim.plants.lip import run_lip

pytestmark = pytest.mark.slow  # whole-body runs: not in the fast tier

ABLATION = SCENARIO_DIR / "ablation_forward.toml"


def test_unknown_strategy_is_refused():
    sc, _ = base_scenario()
    with pytest.raises(ValueError,
                       match="unknown strategy 'ankle'; one of stabilizer, zmp, full, hip, timing"):
        apply(sc, "ankle")


@pytest.mark.parametrize("strategy", ["stabilizer", "zmp", "full"])
def test_strategies_switch_off_what_they_say(strategy):
    """A 30 N*s push on the LIP: stabilizer only never re-plans away from the nominal plan,
    ZMP-only re-plans the ZMP but no footstep, full may do both."""
    sc, t = base_scenario(impulse=30.0, after=2.0)
    run = run_lip(sc, strategy=strategy)
    tr = run.trace
    after = tr.t >= t
    assert np.all(np.abs(tr.virt[after]).max() > 0.0)  # the stabilizer saturated in all three
    deltas = np.array([p.delta for _, p in tr.plans])
    if strategy != "full":
        assert np.all(deltas == 0.0)
    shadow_t, shadow_ref, _ = tr.shadows[0]
    k = np.searchsorted(tr.t, shadow_t[0] - 1e-9)
    shift = np.abs(tr.p_ref[k:k + len(shadow_t)] - shadow_ref[:len(tr.t) - k]).max()
    if strategy == "stabilizer":
        assert shift < 1e-9  # the unpushed plan, to rounding (the shadow plans afresh)
    else:
        assert shift > 0.01


def test_one_push_keeps_that_push_and_cuts_the_run():
    sc = load_scenario(ABLATION)
    alone = one_push(sc, 1)
    assert alone.push == (sc.push[1],)
    assert alone.duration == pytest.approx(sc.push[1].t + sc.push[1].duration + AFTER)


def test_check_names_each_miss():
    sc = load_scenario(ABLATION)
    n = len(sc.push)
    want = sc.expect.ablation
    outcomes = [Outcome(s, i, getattr(want, s)[i] == "survived", None, None, None, None, None)
                for s in ("stabilizer", "zmp", "full") for i in range(n)]
    assert check(sc, outcomes) == []
    flipped = dataclasses.replace(outcomes[0], survived=not outcomes[0].survived)
    failed = check(sc, [flipped, *outcomes[1:]])
    assert len(failed) == 1 and failed[0].startswith("ablation.stabilizer[0]")


def test_ablation_scenario_holds_and_footsteps_extend_survival(tmp_path):
    """`pushsim ablate` on the whole-body robot: each strategy survives what its table says,
    and the full optimization survives every push an ablated one does, and more."""
    assert main(["ablate", str(ABLATION), "--out", str(tmp_path), "--jobs", "2",
                 "--strategies", "stabilizer,zmp,full"]) == 0
    result = json.loads((tmp_path / "ablation.json").read_text())
    assert result["expectations"]["held"]
    survived = {s: {r["index"] for r in result["runs"] if r["strategy"] == s and r["survived"]}
                for s in ("stabilizer", "zmp", "full")}
    assert survived["stabilizer"] | survived["zmp"] < survived["full"]
    assert (tmp_path / "ablation.png").stat().st_size > 10_000


def test_ablate_refuses_an_unknown_strategy(tmp_path, capsys):
    assert main(["ablate", str(ABLATION), "--strategies", "full,nope",
                 "--out", str(tmp_path / "x")]) == 2
    assert "--strategies" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_ablate_refuses_a_scenario_without_pushes(tmp_path, capsys):
    assert main(["ablate", str(SCENARIO_DIR / "stand.toml"),
                 "--out", str(tmp_path / "x")]) == 2
    assert "no [[push]] to ablate" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
