"""Any scenario document is refused naming a field, or runs to a clean verdict.

Property-based (hypothesis, derandomized so that CI runs the same examples every time):
documents of random keys, types and magnitudes, NaN and infinities, deep and huge values,
written as TOML files. Each is either refused by ``pushsim check`` with exit 2, every
message naming the file and a field, or valid; a valid one runs on the two-LIP model to a
verdict in bounded time, with a summary.json free of NaN and Infinity.
"""

from __future__ import annotations

import json
import math
import re
import time
from pathlib import Path

import hypothesis
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pushsim
from pushsim.sim.cli import main
from pushsim.sim.config.scenario import ScenarioError, load_scenario

pytestmark = pytest.mark.slow  # whole-body runs: not in the fast tier

BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _float(v: float) -> str:
    if math.isnan(v):
        return "nan"
    return ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        out = "true" if v else "false"
    elif isinstance(v, int):
        out = str(v)
    elif isinstance(v, float):
        out = _float(v)
    elif isinstance(v, str):
        out = json.dumps(v)
    elif isinstance(v, list):
        out = "[" + ", ".join(_toml_value(x) for x in v) + "]"
    elif isinstance(v, dict):
        out = "{" + ", ".join(f"{_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    else:
        raise TypeError(type(v))
    return out


def _key(k: str) -> str:
    return k if BARE.match(k) else json.dumps(k)


def _toml(doc: dict) -> str:
    return "\n".join(f"{_key(k)} = {_toml_value(v)}" for k, v in doc.items()) + "\n"


# numbers a user or a typo gives: sane ones, edge ones, absurd ones
wild_float = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-9, 1e-6, 1e12, -1.0, 1e308]),
)
scalar = st.one_of(wild_float, st.integers(-10**6, 10**6), st.booleans(),
                   st.text(max_size=8))
junk = st.recursive(scalar, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(min_size=1, max_size=6), inner,
                                                 max_size=4)), max_leaves=12)


def _maybe(value_strategy, other=junk):
    """Usually a plausible value, sometimes anything at all."""
    return st.one_of(value_strategy, value_strategy, value_strategy, other)


command = st.fixed_dictionaries({}, optional={
    "t": _maybe(st.floats(0.0, 5.0)), "vx": _maybe(st.floats(-0.6, 0.6)),
    "vy": _maybe(st.floats(-0.3, 0.3)), "yaw_rate": _maybe(st.floats(-1.0, 1.0))})
gait = st.fixed_dictionaries({}, optional={
    "start": _maybe(st.floats(0.0, 2.0)),
    "step_time": _maybe(st.sampled_from([0.3, 0.5, 0.75, 1.0, 0.7513, 2.5])),
    "double_support_time": _maybe(st.sampled_from([0.002, 0.1, 0.25, 0.4, 0.2501])),
    "first_swing": _maybe(st.sampled_from(["left", "right"])),
    "steps": _maybe(st.integers(0, 12)),
    "commands": _maybe(st.lists(command, min_size=1, max_size=2)),
})
push = st.fixed_dictionaries({"t": _maybe(st.floats(0.0, 8.0))}, optional={
    "impulse": _maybe(st.floats(0.0, 80.0)), "peak_force": _maybe(st.floats(0.0, 2000.0)),
    "duration": _maybe(st.floats(0.0, 0.3)),
    "direction": _maybe(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3)),
    "body": _maybe(st.sampled_from(["torso", "pelvis", "tail"]))})
document = st.fixed_dictionaries(
    {"name": _maybe(st.sampled_from(["fuzz", "fuzz-2", "Bad Name"])),
     "duration": _maybe(st.floats(0.5, 4.0))},
    optional={
        "model": _maybe(st.sampled_from(["lip", "mujoco"])),
        "seed": _maybe(st.integers(0, 2**40)),
        "gait": _maybe(gait),
        "push": _maybe(st.lists(push, max_size=3)),
        "planner": _maybe(st.fixed_dictionaries({}, optional={
            "footstep_optimization": st.booleans(), "horizon_steps": st.integers(0, 8)})),
        "robot": _maybe(st.fixed_dictionaries({}, optional={
            "preset": st.sampled_from(["ideal", "realistic", "heroic"]),
            "latency": wild_float})),
        "world": _maybe(st.fixed_dictionaries({}, optional={"friction": wild_float})),
        "expect": _maybe(st.fixed_dictionaries({}, optional={"fall": st.booleans()})),
        "extra_key": junk,
    })

FIELD_LINE = re.compile(r"^(?P<src>.+?\.toml): (?P<field>[^:]+): .+")


# the same examples every run (CI reproducible), nothing written to a database; each
# example writes its own file into the test's tmp_path, which is safe to share
FIXED = dict(derandomize=True, database=None, deadline=None, suppress_health_check=[
    HealthCheck.function_scoped_fixture, HealthCheck.too_slow, HealthCheck.filter_too_much])


def _loaded(tmp_path, doc: dict) -> tuple[Path, ScenarioError | None]:
    """The document written as a TOML file, and the loader's refusal of it (None: valid)."""
    path = tmp_path / "fuzz.toml"
    path.write_text(_toml(doc), encoding="utf-8")
    try:
        load_scenario(path)
    except ScenarioError as exc:
        return path, exc
    return path, None


@settings(max_examples=300, **FIXED)
@given(doc=document)
def test_any_document_is_refused_naming_a_field_or_accepted(tmp_path, doc):
    path, exc = _loaded(tmp_path, doc)
    if exc is not None:
        assert exc.messages
        for line in exc.messages:
            m = FIELD_LINE.match(line)
            assert m is not None and m["src"] == str(path), line
            assert m["field"].strip(), line
        assert main(["check", str(path)]) == 2
        return
    assert main(["check", str(path)]) == 0


@settings(max_examples=12, **FIXED)
@given(doc=document)
def test_a_valid_document_runs_to_a_clean_verdict_on_the_lip(tmp_path, doc):
    path, exc = _loaded(tmp_path, doc)
    hypothesis.assume(exc is None)
    out = tmp_path / "run"
    t0 = time.perf_counter()
    summary = pushsim.run(path, model="lip", log=False, out=out)
    assert time.perf_counter() - t0 < 120.0  # at most 4 s simulated: seconds, not minutes
    text = (out / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert isinstance(summary["fell"], bool)
    if summary["fell"]:
        assert summary["fall_time"] is not None and summary["fall_reason"]
