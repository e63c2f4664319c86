"""Every controller constant is settable from a scenario's [controller] table, bounded, and
listed by ``pushsim params`` (pushsim.sim.config.controller)."""

from __future__ import annotations

import json

import pytest

from pushsim.sim.cli import main
from pushsim.sim.config.controller import HIP_PARAMS, PARAMS, WholeBodyParams, as_dict, params_of
from pushsim.sim.config.scenario import ScenarioError, load_scenario
from pushsim.sim.experiments.pushmap import Cell, cell_key
from pushsim.stabilizer.hip import HipParams

BASE = 'name = "ctl"\nduration = 1.0\n[gait]\nsteps = 0\n'


def _write(tmp_path, extra: str):
    path = tmp_path / "ctl.toml"
    path.write_text(BASE + extra, encoding="utf-8")
    return path


def test_every_constant_is_documented_and_its_default_inside_its_bound():
    assert set(PARAMS) == set(WholeBodyParams._fields)
    assert set(HIP_PARAMS) == set(HipParams._fields)
    defaults = as_dict(WholeBodyParams(hip=HipParams()))
    for table, values in ((PARAMS, defaults), (HIP_PARAMS, defaults["hip"])):
        for name, p in table.items():
            assert p.unit and p.meaning, name
            if p.low is None:
                continue
            assert p.reason, name
            value = values[name]
            if value is None:
                assert p.off is not None, name  # None is spelled in a scenario
                continue
            for v in value if isinstance(value, list) else [value]:
                assert p.low <= v <= p.high, (name, v)


def test_a_controller_table_sets_the_constants_in_force(tmp_path):
    sc = load_scenario(_write(tmp_path, "[controller]\ndamping = 120\nforce_damping = \"off\"\n"
                                        "alpha = 6.0\nswing_level = false\n"
                                        "[controller.hip]\nrelease = 0.8\n"))
    p = params_of(sc.controller, hip_on=False)
    assert p == WholeBodyParams(damping=120.0, force_damping=None, alpha=6.0, swing_level=False)
    assert isinstance(p.damping, float)
    hip = params_of(sc.controller, hip_on=True).hip
    assert hip == HipParams(release=0.8)
    assert params_of(load_scenario("stand").controller, hip_on=False) == WholeBodyParams()


def test_a_strategy_sets_its_own_constants_and_a_scenario_overrides_them(tmp_path):
    """all and capture hold the CoM's height in the IK (1000); the paper stack keeps 20;
    a scenario's [controller] entry wins over the strategy's."""
    from pushsim.sim.config.strategy import HELD_HEIGHT_COST, STRATEGIES, controller_layers

    plain = load_scenario("stand").controller
    for strategy in STRATEGIES:
        p = params_of(plain, False, controller_layers(strategy))
        held = strategy in ("all", "capture")
        assert p.com_height_cost == (HELD_HEIGHT_COST if held else 20.0), strategy
        assert p._replace(com_height_cost=20.0) == WholeBodyParams()  # nothing else
    given = load_scenario(_write(tmp_path, "[controller]\ncom_height_cost = 20\n")).controller
    assert params_of(given, False, controller_layers("all")).com_height_cost == 20.0
    # the map's cache key follows the constants the strategy sets
    sc = load_scenario("walk_in_place")
    cell = Cell("ss_mid", 0.0)
    assert cell_key("v", sc, "mujoco", "all", cell, 1.0) != \
        cell_key("v", sc.replace(controller={"com_height_cost": 20.0}), "mujoco", "all", cell,
                 1.0)


@pytest.mark.parametrize("extra, field, words", [
    ("[controller]\ndampin = 120\n", "controller.dampin", "unknown key"),
    ("[controller]\ndamping = 1e6\n", "controller.damping", "<= 2000"),
    ("[controller]\nforce_damping = \"of\"\n", "controller.force_damping", "off"),
    ("[controller.hip]\nrelease = 0.0\n", "controller.hip.release", ">= 0.01"),
    ("[controller.hip]\nspeed = 1.0\n", "controller.hip.speed", "unknown key"),
])
def test_a_bad_controller_entry_is_refused_naming_it(tmp_path, capsys, extra, field, words):
    path = _write(tmp_path, extra)
    with pytest.raises(ScenarioError) as e:
        load_scenario(path)
    assert any(f"{path}: {field}" in m and words in m for m in e.value.messages), e.value
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err


def test_pushsim_params_lists_every_constant(tmp_path, capsys):
    assert main(["params", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["controller"]) == set(PARAMS) - {"hip"}
    assert set(doc["hip"]) == set(HIP_PARAMS)
    assert doc["controller"]["damping"]["value"] == WholeBodyParams().damping
    assert doc["controller"]["damping"]["unit"] == "N·m·s/rad"
    path = _write(tmp_path, "[controller]\ndamping = 120\n")
    assert main(["params", str(path)]) == 0
    out = capsys.readouterr().out
    assert "damping = 120 N·m·s/rad" in out and "plan_margin = 0.03 m" in out
    assert max(len(line) for line in out.splitlines()) <= 80


def test_the_map_cache_key_changes_with_the_constants(tmp_path):
    plain = load_scenario("walk_in_place")
    tuned = plain.replace(controller={"damping": 120.0})
    cell = Cell("ss_mid", 0.0)
    keys = {cell_key("v", s, "mujoco", "full", cell, 1.0) for s in (plain, tuned)}
    assert len(keys) == 2


def test_a_run_with_a_controller_table_records_the_constants(tmp_path):
    import pushsim

    path = _write(tmp_path, "[controller]\ndamping = 120\n[expect]\nfall = false\n")
    result = pushsim.run(path, log=False, out=tmp_path / "run")
    assert not result.fell and result.held
    assert result["controller"]["damping"] == 120.0
    assert result["controller"]["hip"] is None
    assert result["controller"]["plan_margin"] == WholeBodyParams().plan_margin
