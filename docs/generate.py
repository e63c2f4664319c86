"""Regenerate the documentation's generated pages and tables from the code and docs/data/.

    python docs/generate.py            # write every generated page and table
    python docs/generate.py --check    # exit 1 naming each page that differs (the test)
    python docs/generate.py --figures  # and draw the maps' figures again from their data
    python docs/generate.py --measure NAME|all   # re-measure data (slow), then write

Generated:

* ``docs/reference/scenario.md``: every scenario field from the pydantic models, with its
  unit and meaning (the models' docstrings), default, bound and the bound's reason
  (``pushsim.sim.config.bounds.FIELD_REASONS``, ``pushsim.sim.config.controller.PARAMS``);
* ``docs/reference/cli.md``: every subcommand and option, from the argparse parser;
* ``docs/reference/params.md``: the controller's constants;
* every block between ``<!-- generated: NAME -->`` and ``<!-- /generated -->`` in the
  pages and the README, rendered by ``TABLES[NAME]`` from the committed data in
  ``docs/data/`` (``docs/data/manifest.json`` says which command, code version and
  machine made each file).
"""

from __future__ import annotations

import argparse
import datetime
import inspect
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import types
import typing
from collections.abc import Callable
from pathlib import Path

from pydantic_core import PydanticUndefined

from pushsim.sim.cli import build_parser
from pushsim.sim.config.bounds import FIELD_REASONS
from pushsim.sim.config.controller import HIP_PARAMS, PARAMS, WholeBodyParams, as_dict
from pushsim.sim.config.scenario import Scenario
from pushsim.sim.experiments.mapfigures import lip_ratio, polar
from pushsim.sim.experiments.protocol import figure as protocol_figure
from pushsim.sim.experiments.pushmap import MapResult
from pushsim.sim.outputs.summary import cpu_model
from pushsim.stabilizer.hip import HipParams

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
DATA = DOCS / "data"
PAGES = [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]
MARK = re.compile(r"(<!-- generated: (?P<name>[a-z0-9_]+) -->\n)(?P<body>.*?)(<!-- /generated -->)",
                  re.S)

# What made each data file: `--measure NAME` runs the command in a scratch folder and keeps
# the file named (the run's summary, a map's map.json, a bench's JSON).
MEASUREMENTS: dict[str, tuple[list[str], str]] = {
    "paper_fig7.json": (["run", "paper_fig7", "--no-log", "--out", "out"], "out/summary.json"),
    "paper_fig7_lip.json": (["run", "paper_fig7", "--model", "lip", "--out", "out"],
                            "out/summary.json"),
    "paper_fig7_realistic.json": (["run", "paper_fig7_realistic", "--no-log", "--out", "out"],
                                  "out/summary.json"),
    "walk_realistic_payload.json": (["run", "walk_realistic_payload", "--no-log", "--out",
                                     "out"], "out/summary.json"),
    "push_beyond_capability.json": (["run", "push_beyond_capability", "--no-log", "--out",
                                     "out"], "out/summary.json"),
    "ablation_forward.json": (["ablate", "ablation_forward", "--out", "out"],
                              "out/ablation.json"),
    "map_walk_in_place.json": (["map", "walk_in_place", "--model", "mujoco", "--out", "out"],
                               "out/map.json"),
    "map_walk_forward.json": (["map", "walk_forward", "--model", "mujoco", "--out", "out"],
                              "out/map.json"),
    "bench_planner.json": (["bench", "planner", "--json", "out.json"], "out.json"),
    "bench_sim.json": (["bench", "sim", "--json", "out.json"], "out.json"),
}
for _d in ("forward", "backward", "left", "right"):
    for _s in ("full", "timing+crossover"):
        MEASUREMENTS[f"capability_lip_{_s}_{_d}.json"] = (
            ["capability", "--model", "lip", "--strategy", _s, "--direction", _d, "--json",
             "out.json"], "out.json")

PROTOCOL_RUNS = [(m, s) for m in ("lip", "mujoco")
                 for s in ("full", "timing+crossover", "all", "capture")]
for _m, _s in PROTOCOL_RUNS:
    MEASUREMENTS[f"protocol_{_m}_{_s}.json"] = (
        ["protocol", "ihmc", "--model", _m, "--strategy", _s, "--out", "out"],
        "out/protocol.json")
# the robot's quick tests in five variants of the pushes' starts: how far one threshold moves
MEASUREMENTS["protocol_mujoco_all_spread.json"] = (
    ["protocol", "ihmc", "--model", "mujoco", "--strategy", "all", "--tests",
     "inward,outward,backward,forward", "--spread", "5", "--out", "out"], "out/protocol.json")


# ---------------------------------------------------------------------------- helpers


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def _data(name: str) -> dict:
    return json.loads((DATA / name).read_text(encoding="utf-8"))


def _made(names: list[str]) -> str:
    """The provenance line under a generated table."""
    manifest = json.loads((DATA / "manifest.json").read_text(encoding="utf-8"))
    parts = []
    for n in names:
        m = manifest[n]
        parts.append(f"`pushsim {' '.join(m['command'])}` ({m['date']}, code {m['code']}, "
                     f"{m['machine']})")
    return "\n*Data: " + "; ".join(parts) + ".*\n"


def _docstring_attributes(cls: type) -> dict[str, str]:
    """``name: text`` of a Google-style ``Attributes:`` section, joined to one line."""
    doc = inspect.getdoc(cls) or ""
    out: dict[str, str] = {}
    if "Attributes:" not in doc:
        return out
    section = doc.split("Attributes:", 1)[1]
    current = None
    for line in section.splitlines():
        if not line.strip():
            continue
        if not line.startswith("    "):
            break
        m = re.match(r"^    ([a-z_, ]+): (.*)$", line)
        if m and not line.startswith("        "):
            current = [n.strip() for n in m.group(1).split(",")]
            for n in current:
                out[n] = m.group(2).strip()
        elif current:
            for n in current:
                out[n] += " " + line.strip()
    return out


def _rst_to_md(text: str) -> str:
    """A docstring's reST inline markup as Markdown: ``x`` and :role:`x` -> `x`."""
    text = re.sub(r":[a-z]+:`~?([^`]+)`", r"`\1`", text)
    return text.replace("``", "`")


def _constraints(annotation: object) -> dict[str, float]:
    """ge/gt/le/lt found anywhere in an annotation (Annotated metadata, unions, tuples)."""
    found: dict[str, float] = {}

    def visit(a: object) -> None:
        if typing.get_origin(a) is typing.Annotated:
            base, *meta = typing.get_args(a)
            for m in meta:
                for key in ("ge", "gt", "le", "lt"):
                    v = getattr(m, key, None)
                    if v is not None:
                        found.setdefault(key, v)
                for sub in getattr(m, "metadata", []) or []:
                    for key in ("ge", "gt", "le", "lt"):
                        v = getattr(sub, key, None)
                        if v is not None:
                            found.setdefault(key, v)
            visit(base)
            return
        for arg in typing.get_args(a):
            visit(arg)

    visit(annotation)
    return found


def _bound_text(c: dict[str, float]) -> str:
    lo = f"≥ {c['ge']:g}" if "ge" in c else f"> {c['gt']:g}" if "gt" in c else ""
    hi = f"≤ {c['le']:g}" if "le" in c else f"< {c['lt']:g}" if "lt" in c else ""
    return ", ".join(x for x in (lo, hi) if x)


def _type_text(annotation: object) -> str:
    """A short, readable type of a field."""
    if typing.get_origin(annotation) is typing.Annotated:
        return _type_text(typing.get_args(annotation)[0])
    origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        return " \\| ".join(f'"{a}"' if isinstance(a, str) else str(a)
                            for a in typing.get_args(annotation))
    if origin in (typing.Union, types.UnionType):
        parts = [_type_text(a) for a in typing.get_args(annotation) if a is not type(None)]
        return " \\| ".join(dict.fromkeys(parts))
    if origin is tuple:
        args = typing.get_args(annotation)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"list of {_type_text(args[0])}"
        return "[" + ", ".join(_type_text(a) for a in args) + "]"
    if isinstance(annotation, type):
        if hasattr(annotation, "model_fields"):
            return "table"
        return {"float": "number", "int": "integer", "bool": "boolean",
                "str": "string"}.get(annotation.__name__, annotation.__name__)
    return str(annotation)


def _default_text(field: object) -> str:
    d = getattr(field, "default", PydanticUndefined)
    if d is PydanticUndefined:
        return "required"
    if d is None:
        return "none"
    if hasattr(type(d), "model_fields"):
        return "(table)"
    if isinstance(d, bool):
        return str(d).lower()
    if isinstance(d, float):
        return f"{d:g}"
    if isinstance(d, tuple):
        if d and hasattr(type(d[0]), "model_fields"):
            return "one command: stand"
        return "[" + ", ".join(f"{x:g}" if isinstance(x, float) else str(x) for x in d) + "]"
    if isinstance(d, str):
        return f'"{d}"'
    return str(d)


def _nested_model(annotation: object) -> type | None:
    if isinstance(annotation, type) and hasattr(annotation, "model_fields"):
        return annotation
    if typing.get_origin(annotation) is typing.Annotated:
        return _nested_model(typing.get_args(annotation)[0])
    for a in typing.get_args(annotation):
        m = _nested_model(a)
        if m is not None:
            return m
    return None


def _is_list(annotation: object) -> bool:
    if typing.get_origin(annotation) is typing.Annotated:
        return _is_list(typing.get_args(annotation)[0])
    if typing.get_origin(annotation) is tuple:
        args = typing.get_args(annotation)
        return len(args) == 2 and args[1] is Ellipsis
    return any(_is_list(a) for a in typing.get_args(annotation)
               if typing.get_origin(annotation) in (typing.Union, types.UnionType))


# ---------------------------------------------------------------------------- reference


def scenario_reference() -> str:
    """docs/reference/scenario.md."""
    out = ["# Scenario files\n",
           "<!-- This page is generated by docs/generate.py from the scenario's pydantic "
           "models (pushsim.sim.config.scenario); edit those, not this. -->\n",
           "A scenario is a TOML file. Every field but `name` and `duration` has a default; "
           "every number must be finite and inside its bound; an unknown key is refused, "
           "naming it. `pushsim check FILE` validates without running. A scenario built in "
           "code (`pushsim.Scenario(...)`, `scenario.replace(...)`) is validated the same "
           "way.\n"]
    tables: list[tuple[str, type, str]] = [("", Scenario, "")]
    seen = set()
    while tables:
        path, cls, title = tables.pop(0)
        if cls in seen:
            continue
        seen.add(cls)
        doc = _rst_to_md((inspect.getdoc(cls) or "").split("\n\n")[0]
                         .split("Attributes:")[0].strip())
        heading = "Top level" if not path else f"`[{path}]`" if not path.endswith("[]") \
            else f"`[[{path[:-2]}]]`"
        out.append(f"\n## {heading}\n\n{doc}\n")
        attrs = _docstring_attributes(cls)
        rows = []
        for name, field in cls.model_fields.items():
            key = field.alias or name
            full = f"{path}.{key}" if path else key
            nested = _nested_model(field.annotation)
            is_list = _is_list(field.annotation)
            if nested is not None:
                sub = f"{full}[]" if is_list else full
                tables.append((sub, nested, ""))
            meaning = attrs.get(name, "")
            reason = ""
            c = _constraints(field.annotation)
            for m in field.metadata:  # a top-level Annotated's constraints land here
                for bk in ("ge", "gt", "le", "lt"):
                    if getattr(m, bk, None) is not None:
                        c.setdefault(bk, getattr(m, bk))
            if path.startswith("controller"):
                table = HIP_PARAMS if path.endswith("hip") else PARAMS
                p = table[name]
                unit = "" if p.unit == "-" else f" [{p.unit}]"
                meaning = p.meaning[0].upper() + p.meaning[1:] + unit + "."
                if p.off:
                    meaning += f' `"{p.off}"` for none.'
                reason = p.reason
            else:
                reason = FIELD_REASONS.get(full.replace("[]", "[]"), "")
                if not reason:
                    reason = FIELD_REASONS.get(re.sub(r"\[\]$", "", full), "")
            if "pattern" in str(field.metadata):
                longest = next((m.max_length for m in field.metadata
                                if getattr(m, "max_length", None)), None)
                c_text = "`[a-z0-9_-]+`" + (f", ≤ {longest} characters" if longest else "")
            else:
                c_text = _bound_text(c)
            default = _default_text(field)
            if path.startswith("controller") and name != "hip":
                d = as_dict(WholeBodyParams(hip=HipParams()))
                v = (d["hip"] if path.endswith("hip") else d)[name]
                off = (HIP_PARAMS if path.endswith("hip") else PARAMS)[name].off
                default = (f'"{off}"' if v is None else str(v).lower() if isinstance(v, bool)
                           else ", ".join(f"{x:g}" if not isinstance(x, bool) else str(x).lower()
                                          for x in v) if isinstance(v, list) else f"{v:g}")
            rows.append([f"`{key}`", _type_text(field.annotation), default,
                         c_text, _rst_to_md(meaning).replace("|", "\\|"), reason])
        out.append(_md_table(["field", "type", "default", "bound", "meaning", "why the bound"],
                             rows))
    out.append("""
## Checks across fields

Besides each field's bound, a scenario must be consistent:

* `gait.step_time` and `gait.double_support_time` are whole control ticks (2 ms), and
  double support is at most half the step;
* every command's landings stay inside the planner's step region (at most
  0.37 m from the stance foot) and turn at most 0.7 rad a step;
* commands are in increasing time order;
* every push ends within the run, and at most 100 pushes (each forks a shadow run);
* a push gives two of `impulse`, `peak_force` and `duration`; its peak force is at most
  20 kN; its `body` is one of the robot's bodies;
* `gait.steps` end within the run;
* `expect.responses` and each `expect.ablation` list have one entry per push.
""")
    return "\n".join(out)


def cli_reference() -> str:
    """docs/reference/cli.md, from the argparse parser."""
    os.environ["COLUMNS"] = "100"  # argparse wraps usage to the terminal's width
    parser = build_parser()
    out = ["# Command line\n",
           "<!-- This page is generated by docs/generate.py from the parser "
           "(pushsim.sim.cli); edit that, not this. -->\n",
           f"{parser.description}\n",
           "Exit codes: 0 ran and every `[expect]` entry held (or none was checked); 1 ran "
           "but an expectation failed; 2 bad input (the message names the file, the field "
           "and the problem; nothing written); 3 not possible on this machine.\n"]

    def actions_of(p: argparse.ArgumentParser) -> list[list[str]]:
        rows = []
        for a in p._actions:  # argparse keeps them here; there is no public accessor
            if isinstance(a, argparse._HelpAction | argparse._SubParsersAction):
                continue
            names = ", ".join(f"`{o}`" for o in a.option_strings) or f"`{a.metavar or a.dest}`"
            default = "" if a.default in (None, False, argparse.SUPPRESS) or not \
                a.option_strings else f"`{a.default}`"
            choices = "" if not a.choices else " One of " + ", ".join(
                f"`{c}`" for c in a.choices) + "."
            help_text = (a.help or "").replace("|", "\\|").replace("[", "\\[")
            rows.append([names, default, help_text + choices])
        return rows

    def walk(p: argparse.ArgumentParser, prefix: str) -> None:
        for a in p._actions:
            if not isinstance(a, argparse._SubParsersAction):
                continue
            helps = {c.dest: c.help for c in a._choices_actions}
            for name, sub in a.choices.items():
                full = f"{prefix} {name}"
                inner = [x for x in sub._actions if isinstance(x, argparse._SubParsersAction)]
                text = helps.get(name) or ""
                out.append(f"\n## `{full}`\n\n{text[:1].upper() + text[1:]}.\n")
                if sub.description:
                    out.append(f"{sub.description}\n")
                out.append("```text\n" + sub.format_usage().strip() + "\n```\n")
                rows = actions_of(sub)
                if rows:
                    out.append(_md_table(["argument", "default", "what"], rows))
                if inner:
                    walk(sub, full)

    walk(parser, "pushsim")
    return "\n".join(out)


def params_reference() -> str:
    """docs/reference/params.md."""
    values = as_dict(WholeBodyParams(hip=HipParams()))

    def rows(table: dict, vals: dict, prefix: str) -> list[list[str]]:
        out = []
        for name, p in table.items():
            if name == "hip":
                continue
            v = vals[name]
            text = (f'"{p.off}"' if p.off else "none") if v is None else \
                ", ".join(f"{x:g}" if isinstance(x, float) else str(x).lower() for x in v) \
                if isinstance(v, list) else str(v).lower() if isinstance(v, bool) else f"{v:g}"
            bound = "" if p.low is None else f"{p.low:g} to {p.high:g}" + \
                (f', or "{p.off}"' if p.off else "")
            out.append([f"`{prefix}{name}`", text, p.unit, bound, p.meaning, p.reason])
        return out

    head = ["constant", "default", "unit", "bound", "meaning", "why the bound"]
    return ("# Controller constants\n\n"
            "<!-- This page is generated by docs/generate.py from "
            "pushsim.sim.config.controller; edit that, not this. -->\n\n"
            "The whole-body controller's constants (`WholeBodyParams`). Any of them can be "
            "set in a scenario's `[controller]` table, the hip strategy's in "
            "`[controller.hip]`; `pushsim params [SCENARIO]` lists the values in force, and "
            "each run's `summary.json` records them under `controller`. How each default "
            "was chosen is in the [lab notebook](../notebook.md).\n\n"
            "```toml\n[controller]\ndamping = 120.0          # N·m·s/rad\n"
            "force_damping = \"off\"\n\n[controller.hip]\nrelease = 0.8            # s\n```\n\n"
            + _md_table(head, rows(PARAMS, values, "")) +
            "\n## `[controller.hip]`\n\nThey act when the strategy turns the hip strategy on "
            "(`hip`, `timing`, `timing+crossover`).\n\n"
            + _md_table(head, rows(HIP_PARAMS, values["hip"], "hip.")))


# ---------------------------------------------------------------------------- results

PHASES = ("ds", "ss_start", "ss_mid", "ss_late")


def _map_table(name: str) -> str:
    m = _data(name)
    lip = {(c["phase"], c["angle"]): c for c in m["lip_map_at_body"]["cells"]}
    rows = []
    for angle in sorted({c["angle"] for c in m["cells"]}):
        cells = {c["phase"]: c for c in m["cells"] if c["angle"] == angle}
        label = next(iter(cells.values()))["name"].replace("toward the ", "").replace(" side", "")
        row = [f"{angle:g}° {label}"]
        for ph in PHASES:
            c, ref = cells.get(ph), lip.get((ph, angle))
            if c is None or c.get("status") != "done":
                row.append("failed")
                continue
            text = f"{c['survived']:.1f}"
            if ref and ref.get("survived"):
                text += f" / {ref['survived']:.1f} ({100 * c['survived'] / ref['survived']:.0f} %)"
            text += f"; bound {c['lip_bound']['steps']:.1f}"
            row.append(text)
        rows.append(row)
    r = m["robot_over_lip"]["at_body"]
    stats = (f"\nRobot / two-LIP model pushed at the torso's height: {100 * r['min']:.0f}–"
             f"{100 * r['max']:.0f} %, mean {100 * r['mean']:.1f} %; {r['at_least_80']} of "
             f"{r['n']} cells ≥ 80 %, {r['at_least_90']} ≥ 90 %. Against the LIP pushed at "
             f"its point mass: mean {100 * m['robot_over_lip']['point_mass']['mean']:.1f} %.\n")
    return (_md_table(["direction", *PHASES], rows) + stats + _made([name]))


def _pushes_table(name: str) -> str:
    s = _data(name)
    rows = []
    for p in s["pushes"]:
        change = p.get("footstep_change")
        mm = (lambda v: "-" if v is None else f"{1e3 * v:.1f}")  # noqa: E731
        rows.append([f"{p['t']:g}", f"{p['impulse']:g}", f"{p['delta_v']:.3f}",
                     str(p.get("response")), mm(p.get("max_virtual_zmp")),
                     mm(p.get("max_zmp_reference_shift")),
                     "-" if change is None else f"{1e3 * change[0]:.0f}, {1e3 * change[1]:.0f}",
                     "yes" if p["survived"] else "**no**"])
    verdict = (f"fell at {s['fall_time']:.2f} s" if s["fell"] else "no fall")
    head = (f"**{s['scenario']}** ({s['model']}, {s['strategy']}): {verdict}, "
            f"{s['steps_taken']} steps, {s['planner']['replans']} re-plans, "
            f"{s['planner']['failures']} not solved strictly.\n\n")
    return head + _md_table(["t [s]", "J [N·s]", "Δv [m/s]", "response", "virtual ZMP [mm]",
                             "ZMP shift [mm]", "footstep change x, y [mm]", "survived"],
                            rows) + _made([name])


def t_paper_robot() -> str:
    """paper_fig7 on the robot: the push table."""
    return _pushes_table("paper_fig7.json")


def t_paper_lip() -> str:
    """paper_fig7 on the two-LIP model: the push table."""
    return _pushes_table("paper_fig7_lip.json")


def t_realistic() -> str:
    """The realistic robot's runs: paper_fig7_realistic, walk_realistic_payload."""
    out = [_pushes_table("paper_fig7_realistic.json"), "\n",
           _pushes_table("walk_realistic_payload.json")]
    return "".join(out)


def t_map_walk_in_place() -> str:
    """The on-the-spot map: robot / two-LIP model at the torso's height per cell."""
    return _map_table("map_walk_in_place.json")


def t_map_walk_forward() -> str:
    """The walking map (0.3 m/s), as the on-the-spot one."""
    return _map_table("map_walk_forward.json")


def t_ablation() -> str:
    """ablation_forward: each push alone under each strategy."""
    a = _data("ablation_forward.json")
    strategies = list(dict.fromkeys(r["strategy"] for r in a["runs"]))
    rows = []
    for i, p in enumerate(a["pushes"]):
        cells = []
        for s in strategies:
            r = next(r for r in a["runs"] if r["index"] == i and r["strategy"] == s)
            cells.append(f"survived ({r['response']})" if r["survived"] else "fell")
        rows.append([f"{p['impulse']:g}", f"{p['delta_v']:.3f}", *cells])
    return (f"**{a['scenario']}** ({a['model']}), each push alone:\n\n"
            + _md_table(["J [N·s]", "Δv [m/s]", *strategies], rows)
            + _made(["ablation_forward.json"]))


def t_capability_lip() -> str:
    """The two-LIP model's capability per direction and strategy, with the LIP bounds."""
    rows, names = [], []
    for d in ("forward", "backward", "left", "right"):
        row = [d]
        for s in ("full", "timing+crossover"):
            n = f"capability_lip_{s}_{d}.json"
            names.append(n)
            c = _data(n)
            row.append(f"{c['survived_impulse']:.1f} N·s (Δv {c['survived_delta_v']:.3f} m/s)")
        lim = _data(f"capability_lip_full_{d}.json")["lip_limits_50ms_half_sine"]
        row.append(f"{lim['no_step']:.1f} / {lim['one_step']:.1f} / {lim['steps']:.1f}")
        rows.append(row)
    return (_md_table(["direction (left foot swinging)", "full (the paper)",
                       "timing+crossover", "LIP bounds: no step / one step / every step [N·s]"],
                      rows) + _made(names[:1])
            + "*Each cell: the same command with its `--strategy` and `--direction`.*\n")


def _protocol_runs() -> list[tuple[str, str, dict]]:
    """The committed protocol results: (model, strategy, protocol.json), in a fixed order."""
    return [(m, st, _data(f"protocol_{m}_{st}.json")) for m, st in PROTOCOL_RUNS
            if (DATA / f"protocol_{m}_{st}.json").is_file()]


def t_protocol() -> str:
    """IHMC's push tests: the Δv each configuration survives, beside IHMC's CI figures."""
    runs = _protocol_runs()
    if not runs:
        return "*Not measured yet.*\n"
    first = runs[0][2]["tests"]
    header = ["test", "Atlas [m/s]", "Valkyrie [m/s]"] + [
        f"{'two-LIP model' if m == 'lip' else 'robot'}, {st} [m/s]" for m, st, _ in runs]
    rows = []
    for i, t in enumerate(first):
        row = [t["test"].replace("_", " "), f"{t['atlas']:g}",
               "–" if t["valkyrie"] is None else f"{t['valkyrie']:g}"]
        for _, _, doc in runs:
            r = doc["tests"][i]
            more = "≥ " if r["failed_dv"] is None else ""
            bound = r.get("lip_bound")
            row.append(f"{more}{r['dv']:.2f} ({r['of_atlas']:.2f}×)"
                       + ("" if bound is None else f", bound {bound['dv']:.2f}"))
        rows.append(row)
    return (_md_table(header, rows) + "\n*Each cell: the largest Δv whose every push is "
            "survived, and its share of Atlas's figure; bisected to "
            f"{runs[0][2]['tol']:g} of Atlas's Δv. Bound: the two-LIP model's, the largest Δv "
            "whose every push its strategy's step region and swing lengths can capture "
            "(\"The LIP's bound\" above). The robot's survival need not be monotone in the "
            "push: a bisection that passes Atlas's figure never probes below it (the lab "
            "notebook has a case).*\n"
            + _made([f"protocol_{m}_{st}.json" for m, st, _ in runs[:1]])
            + "*Each column: the same command with its `--model` and `--strategy`.*\n")


def t_protocol_spread() -> str:
    """The robot's quick tests in variants of the pushes' starts: each threshold, the median."""
    name = "protocol_mujoco_all_spread.json"
    if not (DATA / name).is_file():
        return "*Not measured yet.*\n"
    doc = _data(name)
    sp0 = doc["tests"][0]["spread"]
    header = ["test", "Atlas [m/s]", *(f"variant {v}" if v else "IHMC's timing"
                                       for v in range(sp0["variants"])), "median", "range"]
    rows = []
    for t in doc["tests"]:
        sp = t["spread"]
        rows.append([t["test"].replace("_", " "), f"{t['atlas']:g}",
                     *(f"{x:.2f}" for x in sp["scales"]), f"**{sp['median']:.2f}**",
                     f"{sp['min']:.2f}–{sp['max']:.2f}"])
    return (_md_table(header, rows) + f"\n*The robot with `{doc['strategy']}`, constant "
            "pushes: each cell the largest scale of Atlas's figure whose every push is "
            f"survived, bisected to {doc['tol']:g}; variant k > 0 moves each push's start "
            f"by a uniform draw within ±{sp0['jitter']:g} of the swing.*\n" + _made([name]))


def t_falls() -> str:
    """push_beyond_capability's fall analysis: what failed first, in time order."""
    s = _data("push_beyond_capability.json")
    fa = s.get("fall_analysis") or {}
    verdict = f"fell at {s['fall_time']:.2f} s ({s['fall_reason']})" if s["fell"] else "no fall"
    out = f"**{s['scenario']}**: {verdict}.\n\n"
    if fa:
        t0 = fa["window"][0]
        rows = [[f"{e['t'] - t0:+.3f}", e["cause"],
                 "" if not e["duration"] else f"{e['duration']:.3f}",
                 str(e["detail"]).replace("|", "\\|")] for e in fa["events"]]
        rows.append([f"{fa['fall']['t'] - t0:+.3f}", "fell", "", str(fa["fall"]["reason"])])
        out += (f"From {fa['since']} at {t0:.3f} s, in time order:\n\n"
                + _md_table(["t − t₀ [s]", "what", "for [s]", "detail"], rows))
    return out + _made(["push_beyond_capability.json"])


def t_performance() -> str:
    """The planner's and the loop's timing (bench planner, bench sim)."""
    p, s = _data("bench_planner.json"), _data("bench_sim.json")
    rows = []
    for key, label in (("qp_solve_ms", "QP solve"), ("cycle_ms", "planner cycle")):
        x = p[key]
        rows.append([label, f"{x['median']:.3f}", f"{x['p99']:.3f}", f"{x['max']:.3f}"])
    t = s["tick_ms"]
    rows.append(["control tick (sensors to joint targets)", f"{t['median']:.3f}",
                 f"{t['p99']:.3f}", f"{t['max']:.3f}"])
    out = _md_table(["[ms]", "median", "p99", "max"], rows)
    out += (f"\nThe whole-body loop, log on: {s['rtf']:.2f}× real time; bare physics "
            f"{s['physics_rtf']:.1f}× (ratio {s['ratio']:.3f}); {p['replans']} re-plans, "
            f"{p['failures']} not solved strictly, {p['capped']} at the iteration cap. "
            f"Machine: {s['cpu']}, {s['cores']} cores.\n")
    return out + _made(["bench_planner.json", "bench_sim.json"])


def t_readme_results() -> str:
    """The README's one results table, each row linking to its page."""
    return _results("docs/results/")


def t_results_overview() -> str:
    """The results overview page's table (the README's, linked from docs/results/)."""
    return _results("")


def _results(prefix: str) -> str:
    paper = _data("paper_fig7.json")
    responses = [p["response"] for p in paper["pushes"]]
    wip = _data("map_walk_in_place.json")["robot_over_lip"]["at_body"]
    wf = _data("map_walk_forward.json")["robot_over_lip"]["at_body"]
    s, b = _data("bench_sim.json"), _data("bench_planner.json")
    cap = {d: _data(f"capability_lip_full_{d}.json")["survived_delta_v"]
           for d in ("forward", "backward", "left", "right")}
    rows = [
        [f"[The paper's experiment]({prefix}paper.md)",
         f"paper_fig7 on the robot: nine pushes survived: {', '.join(responses)}"
         if not paper["fell"] else "paper_fig7: fell"],
        [f"[Push-recovery maps]({prefix}maps.md)",
         f"robot / two-LIP model, 32 cells each: on the spot {100 * wip['min']:.0f}–"
         f"{100 * wip['max']:.0f} % (mean {100 * wip['mean']:.0f} %), walking at 0.3 m/s "
         f"{100 * wf['min']:.0f}–{100 * wf['max']:.0f} % (mean {100 * wf['mean']:.0f} %)"],
        [f"[Capability]({prefix}capability.md)",
         "two-LIP model, paper's strategy, start of single support: Δv "
         + ", ".join(f"{d} {v:.2f}" for d, v in cap.items()) + " m/s"],
        [f"[Performance]({prefix}performance.md)",
         f"whole-body loop {s['rtf']:.1f}× real time, control tick median "
         f"{s['tick_ms']['median']:.2f} ms, QP median {b['qp_solve_ms']['median']:.3f} ms "
         f"({s['cpu']})"],
    ]
    protocol = {(m, st): doc for m, st, doc in _protocol_runs()}
    best = protocol.get(("mujoco", "full")) or protocol.get(("lip", "full"))
    if best is not None:
        who = "robot" if best["model"] == "mujoco" else "two-LIP model"
        rows.insert(3, [f"[IHMC's push protocol]({prefix}protocol.md)",
                        f"{who}, paper's strategy, share of Atlas's CI Δv: " + ", ".join(
                            f"{r['test'].replace('_', ' ')} {r['of_atlas']:.2f}"
                            for r in best["tests"] if not r["test"].startswith("long"))])
    return _md_table(["result", "measured"], rows)


TABLES: dict[str, Callable[[], str]] = {
    "paper_robot": t_paper_robot, "paper_lip": t_paper_lip, "realistic": t_realistic,
    "map_walk_in_place": t_map_walk_in_place, "map_walk_forward": t_map_walk_forward,
    "ablation": t_ablation, "capability_lip": t_capability_lip, "falls": t_falls,
    "protocol": t_protocol,
    "protocol_spread": t_protocol_spread,
    "performance": t_performance, "readme_results": t_readme_results,
    "results_overview": t_results_overview,
}
GENERATED_PAGES: dict[Path, Callable[[], str]] = {
    DOCS / "reference" / "scenario.md": scenario_reference,
    DOCS / "reference" / "cli.md": cli_reference,
    DOCS / "reference" / "params.md": params_reference,
}


def render() -> dict[Path, str]:
    """Every generated file's text as it should be: whole pages and marked blocks."""
    out = {path: fn() for path, fn in GENERATED_PAGES.items()}
    for page in PAGES:
        if page in out or not page.is_file():
            continue
        text = page.read_text(encoding="utf-8")

        def sub(m: re.Match) -> str:
            name = m.group("name")
            if name not in TABLES:
                raise SystemExit(f"{page}: unknown generated block {name!r}")
            return m.group(1) + TABLES[name]() + m.group(4)

        new = MARK.sub(sub, text)
        if new != text:
            out[page] = new
        elif MARK.search(text):
            out[page] = text
    return out


def measure(names: list[str]) -> None:
    """Run each measurement's command in a scratch folder; keep its file in docs/data."""
    manifest_path = DATA / "manifest.json"
    manifest = json.loads(manifest_path.read_text()) if manifest_path.is_file() else {}
    code = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, text=True, check=False,
                          capture_output=True).stdout.strip() or "unknown"
    for name in names:
        command, keep = MEASUREMENTS[name]
        with tempfile.TemporaryDirectory() as tmp:
            print(f"measure {name}: pushsim {' '.join(command)}", flush=True)
            rc = subprocess.run([sys.executable, "-m", "pushsim", *command], cwd=tmp,
                                check=False).returncode
            if rc not in (0, 1):
                raise SystemExit(f"{name}: pushsim exited {rc}")
            DATA.mkdir(parents=True, exist_ok=True)
            shutil.copy(Path(tmp) / keep, DATA / name)
        manifest[name] = {"command": command, "date": datetime.date.today().isoformat(),
                          "code": code, "machine": f"{cpu_model()}, {os.cpu_count()} cores, "
                          f"{platform.machine()}"}
        manifest_path.write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")


def figures() -> list[Path]:
    """The maps' figures in docs/, drawn again from their committed map.json."""
    written = []
    for name in ("walk_in_place", "walk_forward"):
        doc = _data(f"map_{name}.json")
        robot = MapResult({k: v for k, v in doc.items() if k not in
                           ("cells", "lip_map", "lip_map_at_body", "robot_over_lip")},
                          doc["cells"])
        lip, lip_at = (MapResult(doc[k]["meta"], doc[k]["cells"]) if k in doc else None
                       for k in ("lip_map", "lip_map_at_body"))
        with tempfile.TemporaryDirectory() as tmp:
            paths = polar(robot, Path(tmp), lip, lip_at)
            shutil.copy(paths[-1], DOCS / f"map_{name}.png")  # map_polar.png: every phase
        lip_ratio(robot, DOCS / f"map_{name}_lip_ratio.png", lip, lip_at)
        written += [DOCS / f"map_{name}.png", DOCS / f"map_{name}_lip_ratio.png"]
    runs = _protocol_runs()
    if runs:
        series = {f"{'two-LIP model' if m == 'lip' else 'robot'}, {st}": doc["tests"]
                  for m, st, doc in runs}
        written.append(protocol_figure(series, DOCS / "protocol_ihmc.png",
                                       "IHMC's push tests: Δv survived, beside IHMC's CI "
                                       "figures (constant 50 ms pushes)"))
    return written


def main(argv: list[str] | None = None) -> int:
    """Write (or ``--check``) every generated page; ``--measure`` first re-measures data."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="only compare; exit 1 on a difference")
    ap.add_argument("--figures", action="store_true",
                    help="also draw the maps' figures in docs/ again from their data")
    ap.add_argument("--measure", nargs="+", metavar="NAME",
                    help=f"re-measure these data files first ('all': every one): "
                         f"{', '.join(MEASUREMENTS)}")
    args = ap.parse_args(argv)
    if args.measure:
        names = list(MEASUREMENTS) if args.measure == ["all"] else args.measure
        unknown = [n for n in names if n not in MEASUREMENTS]
        if unknown:
            ap.error(f"unknown data {unknown}; one of {', '.join(MEASUREMENTS)}")
        measure(names)
    stale = []
    for path, text in render().items():
        old = path.read_text(encoding="utf-8") if path.is_file() else None
        if old != text:
            stale.append(path)
            if not args.check:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(text, encoding="utf-8")
    for path in stale:
        shown = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
        print(f"{'differs' if args.check else 'wrote'}: {shown}")
    if args.figures and not args.check:
        for path in figures():
            print(f"drew: {path.relative_to(ROOT)}")
    return 1 if (args.check and stale) else 0


if __name__ == "__main__":
    sys.exit(main())

