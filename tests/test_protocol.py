"""IHMC's push protocol (pushsim.sim.experiments.protocol, ``pushsim protocol ihmc``): the
tests as scenarios in gait terms, the bisection of one scale, and a smoke run."""

from __future__ import annotations

import json

import pytest

from pushsim.sim.cli import main
from pushsim.sim.config import bounds
from pushsim.sim.config.scenario import load_scenario, parse_scenario
from pushsim.sim.experiments import protocol
from pushsim.sim.experiments.protocol import (
    IHMC,
    TESTS,
    max_scale,
    scenario_of,
    scenario_table,
    scenario_toml,
    threshold,
)
from pushsim.sim.robot.model import MASS


def test_the_quick_tests_push_three_left_swings_with_ihmcs_fractions_and_sizes():
    for test in (t for t in IHMC if not t.long):
        sc = scenario_of(test, 1.0)
        g = sc.gait
        assert g.step_time * 0.4 == pytest.approx(0.3)  # 0.3 m steps at 0.4 m/s
        for push, k, (at, rel) in zip(sc.push, protocol.QUICK_STEPS, test.pushes, strict=True):
            assert k % 2 == 0 and g.first_swing == "left"  # a left swing
            assert push.t == pytest.approx(g.time_in(k, at))
            assert push.profile == "constant" and push.duration == 0.05
            assert push.magnitude == pytest.approx(test.atlas * rel * MASS)
            assert push.peak == pytest.approx(test.atlas * rel * MASS / 0.05)  # dv m / 0.05 s
            assert push.direction == pytest.approx(test.direction)  # straight: heading = world
        assert sc.duration >= sc.push[-1].t + test.steps_after * g.step_time
    assert TESTS["inward"].direction[1] < 0 < TESTS["outward"].direction[1]  # left swings


def test_the_long_push_holds_most_of_a_right_swing():
    for test in (t for t in IHMC if t.long):
        sc = scenario_of(test, 0.5)
        (push,) = sc.push
        assert protocol.LONG_STEP % 2 == 1  # a right swing
        assert push.duration == pytest.approx(0.8 * sc.gait.single_support_time)
        assert push.t == pytest.approx(sc.gait.time_in(protocol.LONG_STEP, 0.1))
        assert push.magnitude == pytest.approx(0.5 * test.atlas * MASS)
    assert TESTS["long_inward"].direction[1] > 0  # toward the left, the stance foot


def test_every_test_is_a_valid_scenario_up_to_the_largest_scale():
    for test in IHMC:
        sc = scenario_of(test, max_scale(test), profile="half_sine")
        assert max(p.dv for p in sc.push) == pytest.approx(bounds.MAX_DV)


@pytest.mark.parametrize("profile", ["constant", "half_sine"])
def test_a_written_scenario_file_reads_back_to_the_same_scenario(tmp_path, profile):
    for test in IHMC:
        table = scenario_table(test, 0.7312345678901234, profile, "realistic")
        table["description"] += ' with "quotes", a \\ and Δv'
        path = tmp_path / f"{test.name}.toml"
        path.write_text(scenario_toml(table, "a comment\nover two lines"), encoding="utf-8")
        assert load_scenario(path) == parse_scenario(table, "the table")
        assert load_scenario(path).push == scenario_of(test, 0.7312345678901234, profile,
                                                       "realistic").push


@pytest.mark.parametrize("edge", [0.0, 0.37, 0.63, 1.0, 1.7])
def test_the_bisection_brackets_the_scale_to_its_tolerance(monkeypatch, edge):
    """With a stand-in plant that survives below ``edge``: the bracket holds the edge."""

    class Result:
        def __init__(self, fell):
            self.fell = fell

    def fake(sc, model, strategy, shadows):
        return Result(max(p.dv for p in sc.push) / (1.0 * TESTS["backward"].atlas) >= edge)

    from pushsim.sim.plants import plant

    monkeypatch.setattr(plant, "simulate", fake)
    r = threshold(TESTS["backward"], tol=0.05, bound=False)
    assert r["scale"] < edge <= r["failed_scale"] or (edge == 0.0 and r["scale"] == 0.0)
    assert r["failed_scale"] - r["scale"] <= 0.05
    assert r["dv"] == pytest.approx(r["scale"] * 0.8, abs=1e-4)
    assert all(ok is (s < edge) for s, ok in r["probes"])


def test_a_test_survived_up_to_the_bound_says_so(monkeypatch):
    class Result:
        fell = False

    from pushsim.sim.plants import plant

    monkeypatch.setattr(plant, "simulate", lambda *a, **k: Result())
    r = threshold(TESTS["inward"], bound=False)
    assert r["scale"] == max_scale(TESTS["inward"]) and r["failed_scale"] is None


def test_a_spread_variant_moves_each_push_start_within_the_jitter_reproducibly():
    for test in IHMC:
        given = [at for at, _ in test.pushes]
        assert list(protocol.starts(test, 0)) == given
        seen = set()
        for v in range(1, 8):
            moved = protocol.starts(test, v)
            assert moved == protocol.starts(test, v)  # the variant's number decides
            assert all(abs(m - g) <= protocol.JITTER + 1e-9 for m, g in zip(moved, given,
                                                                           strict=True))
            assert moved != tuple(given)
            seen.add(moved)
            sc = scenario_of(test, 0.5, variant=v)
            assert [p.at for p in sc.push] == pytest.approx(list(moved))
            assert [p.dv for p in sc.push] == [p.dv for p in scenario_of(test, 0.5).push]
        assert len(seen) == 7  # every variant its own


def test_a_spread_reports_each_variants_threshold_and_their_median(monkeypatch):
    """A stand-in plant whose edge depends on the first push's start: the spread holds
    each variant's own bisection, variant 0 is the record, median and range from them."""
    test = TESTS["forward"]

    class Result:
        def __init__(self, fell):
            self.fell = fell

    def edge(sc):  # survives below 1 + 10 x (how far the first push moved)
        return 1.0 + 10.0 * (sc.push[0].at - test.pushes[0][0])

    def fake(sc, model, strategy, shadows):
        return Result(max(p.dv for p in sc.push) / test.atlas >= edge(sc))

    from pushsim.sim.plants import plant

    monkeypatch.setattr(plant, "simulate", fake)
    (r,) = protocol.run_protocol(("forward",), spread=5, tol=0.01)
    assert r["variant"] == 0 and r["starts"] == [at for at, _ in test.pushes]
    sp = r["spread"]
    assert sp["variants"] == 5 and len(sp["scales"]) == 5 and sp["scales"][0] == r["scale"]
    for scale, starts in zip(sp["scales"], sp["starts"], strict=True):
        assert scale < 1.0 + 10.0 * (starts[0] - test.pushes[0][0]) <= scale + 0.01
    assert sp["min"] <= sp["median"] <= sp["max"] and sp["min"] < sp["max"]
    assert sp["median"] == pytest.approx(sorted(sp["scales"])[2])


def test_spread_out_of_range_is_a_clear_error(tmp_path, capsys):
    assert main(["protocol", "ihmc", "--spread", "0", "--out", str(tmp_path / "p")]) == 2
    assert "--spread" in capsys.readouterr().err
    assert not (tmp_path / "p").exists()


@pytest.mark.slow
def test_protocol_smoke_on_the_two_lip_model(tmp_path, capsys):
    """One test (the long inward push: the shortest walk), a coarse tolerance: the table,
    protocol.json, its figure, the LIP's bound, and a probe repeated from its file."""
    out = tmp_path / "p"
    assert main(["protocol", "ihmc", "--tests", "long_inward", "--tol", "0.25", "--jobs", "1",
                 "--out", str(out), "--json", str(tmp_path / "p.json")]) == 0
    doc = json.loads((out / "protocol.json").read_text())
    assert json.loads((tmp_path / "p.json").read_text()) == doc
    (r,) = doc["tests"]
    assert r["test"] == "long_inward" and r["atlas"] == 0.45 and r["valkyrie"] is None
    assert r["failed_scale"] - r["scale"] <= 0.25 and 0.0 < r["dv"] < r["failed_dv"]
    assert (out / "protocol.png").is_file() and not (out / "protocol.incomplete").exists()
    assert "long_inward" in capsys.readouterr().out
    # the model survives no more than its own bound allows
    bound = r["lip_bound"]
    assert len(bound["pushes"]) == 1 and bound["scale"] == bound["pushes"][0]["scale"]
    assert r["scale"] <= bound["scale"] + 1e-9
    # each probe at the bracket's ends, as a file pushsim run repeats, outcome checked
    test = TESTS["long_inward"]
    survives, falls = out / "scenarios" / "ihmc_long_inward_survives.toml", \
        out / "scenarios" / "ihmc_long_inward_falls.toml"
    assert load_scenario(falls).push == scenario_of(test, r["failed_scale"]).push
    assert load_scenario(survives).push == scenario_of(test, r["scale"]).push
    assert load_scenario(falls).model == "lip"
    assert main(["run", str(falls), "--strategy", "full",
                 "--out", str(tmp_path / "r")]) == 0
    assert json.loads((tmp_path / "r" / "summary.json").read_text())["fell"] is True


@pytest.mark.slow
@pytest.mark.parametrize("strategy", ["full", "all"])
def test_the_bound_of_every_quick_push_is_its_own_and_the_strategys(strategy):
    """lip_bounds on the three pushes of a quick test: each push's bound from its own
    instant of one unpushed walk, and the larger region and swings of all raise it."""
    full = protocol.lip_bounds(TESTS["outward"], "full")
    b = full if strategy == "full" else protocol.lip_bounds(TESTS["outward"], strategy)
    assert [p["t"] for p in b["pushes"]] == [p.start for p in scenario_of(TESTS["outward"], 1).push]
    assert b["scale"] == min(p["scale"] for p in b["pushes"])
    if strategy == "all":
        assert all(x["dv_bound"] > y["dv_bound"] for x, y in zip(b["pushes"], full["pushes"],
                                                                 strict=True))


@pytest.mark.parametrize(("args", "says"), [
    (["--tests", "sideways"], "--tests: unknown test 'sideways'"),
    (["--tol", "0"], "--tol: must be a finite number in [0.005, 0.5]"),
    (["--jobs", "0"], "--jobs: must be >= 1"),
    (["--address", "1.2.3.4:1"], "--address: only with --backend ray"),
    (["--json", "/nonexistent/p.json"], "--json /nonexistent/p.json: no folder"),
])
def test_bad_input_is_refused_naming_the_option(tmp_path, capsys, args, says):
    out = tmp_path / "o"
    assert main(["protocol", "ihmc", *args, "--out", str(out)]) == 2
    assert says in capsys.readouterr().err and not out.exists()
