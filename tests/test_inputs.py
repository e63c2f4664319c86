"""Bad input of every kind is refused cleanly: exit 2, the file or option named, no
traceback, nothing written; paths and user strings are printed as they are."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pushsim
from pushsim.sim.cli import main
from pushsim.sim.config.scenario import ScenarioError, load_scenario

GOOD = 'name = "ok"\nmodel = "lip"\nduration = 2.0\n'


def _refused(capsys, argv, *words):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    for w in words:
        assert w in err, err
    return err


@pytest.mark.parametrize("data, byte, offset", [
    (GOOD.encode() + 'description = "caf\u00e9"\n'.encode("latin-1"), 0xE9, len(GOOD) + 18),
    (GOOD.encode("utf-16"), 0xFF, 0),
])
def test_a_file_that_is_not_utf8_is_refused_saying_where(tmp_path, capsys, data, byte, offset):
    path = tmp_path / "enc.toml"
    path.write_bytes(data)
    want = f"{path}: not UTF-8 (byte 0x{byte:02x} at offset {offset})"
    _refused(capsys, ["check", str(path)], want)
    with pytest.raises(ScenarioError) as e:
        pushsim.load_scenario(path)
    assert e.value.messages == [want]


def test_paths_with_brackets_are_printed_as_they_are(tmp_path, capsys):
    folder = tmp_path / "d[/b]" / "o2[red]x"
    folder.mkdir(parents=True)
    path = folder / "x.toml"
    path.write_text(GOOD, encoding="utf-8")
    assert main(["check", str(path)]) == 0
    assert str(path) in capsys.readouterr().out
    out = tmp_path / "o[/b]"
    assert main(["run", str(path), "--out", str(out), "--no-log"]) == 0
    text = capsys.readouterr().out.replace("\n", "")
    assert str(out / "summary.json") in text and (out / "summary.json").is_file()


def test_the_lip_note_names_the_sections(tmp_path, capsys):
    path = tmp_path / "real.toml"
    path.write_text(GOOD + '[robot]\npreset = "realistic"\n', encoding="utf-8")
    assert main(["check", str(path)]) == 0
    assert main(["run", str(path), "--out", str(tmp_path / "r"), "--no-log"]) == 0
    assert "[robot], [sensors] and [world] apply" in capsys.readouterr().err


def test_a_name_too_long_for_a_folder_is_refused_by_check(tmp_path, capsys):
    path = tmp_path / "long.toml"
    path.write_text(GOOD.replace('"ok"', '"' + "a" * 300 + '"'), encoding="utf-8")
    err = _refused(capsys, ["check", str(path)], f"{path}: name:", "at most 100 characters")
    assert len(err) < 400  # the 300 characters are not echoed whole
    assert not (tmp_path / "runs").exists()


def _number_fields() -> list[tuple[str, str]]:
    """Every number field of a scenario, as (table header, key), from the scenario reference."""
    from pathlib import Path

    fields, header = [], ""
    page = Path(__file__).resolve().parents[1] / "docs" / "reference" / "scenario.md"
    for line in page.read_text(encoding="utf-8").splitlines():
        if line.startswith("## "):
            header = "" if "Top level" in line else line[3:].strip("`")
        elif line.startswith("| `") and line.split("|")[2].strip().startswith("number"):
            fields.append((header, line.split("`")[1]))
    return fields


NUMBER_FIELDS = _number_fields()


@pytest.mark.parametrize("value", ["1e300", "-1e300"])
def test_a_huge_value_in_any_number_field_is_refused_in_a_short_line(tmp_path, value):
    """Every number field (the reference lists them) given +-1e300: a ScenarioError whose
    lines stay short (a value is printed in a few digits, never 300), or a valid scenario."""
    assert len(NUMBER_FIELDS) > 40  # the reference was read
    first = {"[[push]]": "t = 1.0\nimpulse = 5.0\n"}
    for header, key in NUMBER_FIELDS:
        entry = {"duration": value} if not header else {}
        text = (f"name = \"ok\"\nmodel = \"lip\"\nduration = {entry.get('duration', '2.0')}\n"
                + (f"{header}\n{first.get(header, '')}" if header else "")
                + (f"{key} = {value}\n" if key != "duration" or header else ""))
        path = tmp_path / "huge.toml"
        path.write_text(text, encoding="utf-8")
        try:
            load_scenario(path)
        except ScenarioError as e:
            assert max(len(m) for m in e.messages) < 300, (header, key, e.messages)


def test_huge_but_finite_numbers_are_handled_as_numbers(tmp_path):
    sc = pushsim.Scenario(name="big", duration=2.0, model="lip",
                          push=(pushsim.Push(t=1.0, impulse=5.0, direction=(1e200, 1e200, 0.0)),))
    assert sc.push[0].direction == pytest.approx((math.sqrt(0.5), math.sqrt(0.5), 0.0))
    path = tmp_path / "yaw.toml"
    path.write_text(GOOD + "[gait]\ncommands = [{ t = 0.0, yaw_rate = 1e300 }]\n",
                    encoding="utf-8")
    with pytest.raises(ScenarioError) as e:
        load_scenario(path)
    assert max(len(m) for m in e.value.messages) < 200


@pytest.mark.parametrize("argv, option", [
    (["capability", "--tol", "0"], "--tol"),
    (["capability", "--tol", "-1"], "--tol"),
    (["capability", "--tol", "nan"], "--tol"),
    (["capability", "--peak", "-5"], "--peak"),
    (["capability", "--peak", "0"], "--peak"),
    (["capability", "--peak", "1e300"], "--peak"),  # a push no scenario allows
    (["capability", "--peak", "50"], "--peak"),  # 600 N*s would take 19 s
    (["capability", "--tol", "1e-300"], "--tol"),  # a bisection that never ends
    (["capability", "--direction", "nan,0,0"], "--direction"),
    (["capability", "--direction=inf,0,0"], "--direction"),
])
def test_cli_numbers_are_checked_naming_the_option(capsys, argv, option):
    _refused(capsys, argv, option)


@pytest.mark.parametrize("command", [["bench", "planner"], ["bench", "sim"],
                                     ["bench", "soak", "--short"], ["capability"], ["map"]])
def test_a_json_file_that_cannot_be_written_is_refused_before_any_work(tmp_path, capsys,
                                                                       command):
    """--json into a missing folder, or onto a folder: exit 2 at once, nothing written."""
    for target, says in ((tmp_path / "missing" / "r.json", "no folder"),
                         (tmp_path, "is a folder")):
        assert main([*command, "--json", str(target),
                     *(["--out", str(tmp_path / "o")] if command == ["map"] else [])]) == 2
        err = capsys.readouterr().err
        assert f"--json {target}: {says}" in err
    assert list(tmp_path.iterdir()) == []


def test_a_damaged_run_folder_is_refused_naming_what_is_damaged(tmp_path, capsys):
    path = tmp_path / "ok.toml"
    path.write_text(GOOD + "[[push]]\nt = 1.0\nimpulse = 5.0\n", encoding="utf-8")
    run = tmp_path / "run"
    assert main(["run", str(path), "--out", str(run)]) == 0
    capsys.readouterr()
    (tmp_path / "afile").write_text("x")
    _refused(capsys, ["report", str(run), "--out", str(tmp_path / "afile")], "--out",
             "a file is there")
    trace = (run / "trace.npz").read_bytes()
    (run / "trace.npz").write_bytes(trace[: len(trace) // 2])
    _refused(capsys, ["report", str(run)], "trace.npz: damaged")
    (run / "trace.npz").write_bytes(trace)
    (run / "summary.json").write_text("")
    _refused(capsys, ["report", str(run)], "summary.json: damaged")


def test_render_refuses_a_still_that_is_not_a_time(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    for name in ("trace.npz", "scenario.json"):
        (run / name).write_text("")
    for bad in ("nan", "-1", "inf"):
        _refused(capsys, ["render", str(run), f"--still={bad}"], "--still")
    assert not any(p.name.startswith("frame_") for p in run.iterdir())


_TOML_BITS = [b'name = "f"\n', b'duration = 2.0\n', b'model = "lip"\n', b'description = "',
              b'[gait]\n', b'[[push]]\n', b't = 1.0\n', b'impulse = 3.0\n', b'"\n', b'[/b]',
              b'[red]', b'\xe9', b'\xff\xfe', b'\x00', b'\xc3\xa9', b'=', b'\n']


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.one_of(st.sampled_from(_TOML_BITS), st.binary(max_size=6)), max_size=14))
def test_any_bytes_are_a_scenario_or_a_refusal_naming_the_file(tmp_path_factory, parts):
    """Any file, UTF-8 or not, markup characters or not: a Scenario, or ScenarioError with
    every line naming the file; never another exception."""
    path = tmp_path_factory.mktemp("fuzz") / "f[x].toml"
    path.write_bytes(b"".join(parts))
    try:
        load_scenario(path, bodies=("torso", "pelvis"))
    except ScenarioError as exc:
        assert exc.messages and all(m.startswith(f"{path}: ") for m in exc.messages)


def test_a_probe_too_small_for_its_peak_lasts_one_physics_step():
    """capability --peak: a bisection's small probe is a one-step push, not a refused one."""
    from pushsim.sim.config import bounds
    from pushsim.sim.experiments.capability import make_push

    small = make_push(1.0, 0.5, peak=20000.0)  # pi * 0.5 / 40000 = 39 us at that peak
    assert small.duration == bounds.PUSH_DURATION[0] and small.magnitude == 0.5
    assert small.peak < 20000.0
    large = make_push(1.0, 100.0, peak=20000.0)
    assert large.peak == pytest.approx(20000.0) and large.magnitude == pytest.approx(100.0)
