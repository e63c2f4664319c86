"""Shared fixtures (the compiled scene and its home-pose data, read-only use), and the
order the suite runs in on its two CI workers."""

from __future__ import annotations

import mujoco
import pytest

from pushsim.sim.robot.model import home_data, load_model

# Modules whose tests share an expensive module fixture (a rendered run, a LIP map, a
# wheel, a long LIP run) run on one xdist worker, so that the fixture is built once, not
# once per worker (`--dist loadgroup`, pyproject.toml).
SHARED_FIXTURE_MODULES = ("test_video", "test_map", "test_lip", "test_packaging")

# Measured seconds of the longest tests, and of the grouped modules as a whole (2-core
# machine, 2026-12-22, pytest 592 s; a test's setup included). Only the order comes from
# them: the longest start first, so that the two workers finish together instead of one
# running the last long test alone. A test not listed counts as short.
SECONDS = {
    "test_soak.py::test_a_minute_of_soak_holds_memory_and_footholds": 65,
    "test_ablate.py::test_ablation_scenario_holds_and_footsteps_extend_survival": 63,
    "test_wholebody.py::test_mujoco_scenario_expectations_hold[paper_fig7]": 40,
    "test_wholebody.py::test_mujoco_scenario_expectations_hold[paper_fig7_realistic]": 38,
    "test_wholebody.py::test_mujoco_scenario_expectations_hold[push_lateral_swing]": 30,
    "test_wholebody.py::test_mujoco_scenario_expectations_hold[push_85_walking]": 28,
    "test_wholebody.py::test_mujoco_scenario_expectations_hold[push_mid_swing]": 28,
    "test_fuzz.py::test_a_valid_document_runs_to_a_clean_verdict_on_the_lip": 23,
    "test_wholebody.py::test_mujoco_scenario_expectations_hold[push_85_in_place]": 23,
    "test_wholebody.py::test_mujoco_scenario_expectations_hold[push_85_torso_walking]": 26,
    "test_wholebody.py::test_mujoco_scenario_expectations_hold[push_85_torso_in_place]": 19,
    "test_wholebody.py::test_mujoco_scenario_expectations_hold[push_lateral_stance]": 21,
    "test_wholebody.py::test_mujoco_scenario_expectations_hold[push_walking]": 21,
    "test_wholebody.py::test_mujoco_scenario_expectations_hold[push_timing]": 20,
    "test_timing.py::test_only_step_timing_survives_timing_forward": 20,
    "test_wholebody.py::test_mujoco_scenario_expectations_hold[push_backward]": 19,
    "test_wholebody.py::test_mujoco_scenario_expectations_hold[ablation_forward]": 18,
    "test_wholebody.py::test_mujoco_scenario_expectations_hold[push_walking_strong]": 16,
    "test_timing.py::test_no_timing_or_crossing_without_a_push_the_clock_cannot_meet"
    "[walk_forward-None]": 15,
    "test_wholebody.py::test_mujoco_scenario_expectations_hold[walk_turn]": 15,
    "test_timing.py::test_a_map_probe_with_timing_agrees_with_the_full_run": 15,
    "test_wholebody.py::test_mujoco_scenario_expectations_hold[walk_realistic_payload]": 12,
    "test_fall.py::test_a_stance_foot_spinning_is_named": 12,
    "test_hip.py::test_only_the_hip_strategy_survives_hip_lateral_stance": 12,
    "test_crossover.py::test_only_crossover_survives_crossover_lateral": 11,
    "test_map": 125, "test_video": 37, "test_lip": 60, "test_packaging": 27,
    # the shared runs' groups: the run, then each test reading it (the browser test in
    # walk_forward's, the fall analysis's check in walk_in_place's)
    "run_walk_in_place": 75, "run_walk_forward": 95,
}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Group the shared-fixture modules, then sort the longest first (stable)."""
    def seconds(item: pytest.Item) -> float:
        shared = item.get_closest_marker("shared_run")
        if shared is not None:
            return SECONDS.get(f"run_{shared.args[0]}", 0.0)
        module = item.path.stem
        if module in SHARED_FIXTURE_MODULES:
            return SECONDS.get(module, 0.0)
        return SECONDS.get(item.nodeid.removeprefix("tests/"), 0.0)

    for item in items:
        shared = item.get_closest_marker("shared_run")
        if shared is not None:
            item.add_marker(pytest.mark.xdist_group(f"run_{shared.args[0]}"))
        elif item.path.stem in SHARED_FIXTURE_MODULES:
            item.add_marker(pytest.mark.xdist_group(item.path.stem))
    items.sort(key=seconds, reverse=True)


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "shared_run(name): reads the worker's one run of the "
                            "built-in scenario `name` (the shared_run fixture); the tests "
                            "marked with the same name run on one worker")


@pytest.fixture(scope="session")
def shared_run(tmp_path_factory):
    """``get(name)``: the :class:`pushsim.Result` of ``pushsim.run(name)`` (its folder
    written, as ``pushsim run`` writes it), run once per worker for the tests marked
    ``shared_run(name)``."""
    import pushsim

    runs: dict = {}

    def get(name: str):
        if name not in runs:
            runs[name] = pushsim.run(name, out=tmp_path_factory.mktemp(name))
        return runs[name]
    return get


@pytest.fixture(scope="session")
def model() -> mujoco.MjModel:
    return load_model()


@pytest.fixture()
def home(model: mujoco.MjModel) -> mujoco.MjData:
    return home_data(model)
