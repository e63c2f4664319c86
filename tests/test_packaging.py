"""The wheel: one `pushsim` namespace with the model and scenarios inside, runnable from
any folder once installed (not editable)."""

from __future__ import annotations

import os
import site
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # whole-body runs: not in the fast tier

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    dist = tmp_path_factory.mktemp("dist")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(REPO), "-w",
                    str(dist)], check=True, capture_output=True)
    (path,) = dist.glob("pushsim-*.whl")
    return path


def test_the_wheel_holds_one_namespace_and_its_data(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"pushsim"}
    for must in ("pushsim/__init__.py", "pushsim/sim/cli/__init__.py", "pushsim/planner/qp.py",
                 "pushsim/stabilizer/ankle.py", "pushsim/models/e2dr/e2dr.xml",
                 "pushsim/models/e2dr/scene.xml", "pushsim/models/e2dr/LICENSE",
                 "pushsim/scenarios/paper_fig7.toml", "pushsim/py.typed"):
        assert must in names, must
    shipped = {Path(n).name for n in names if n.startswith("pushsim/scenarios/")}
    assert shipped == {p.name for p in (REPO / "scenarios").glob("*.toml")}  # the same files
    assert not any(n.startswith(("pushsim/tests/", "pushsim/docs/")) for n in names)
    assert wheel.stat().st_size < 1_000_000


def test_installed_wheel_runs_from_an_empty_folder(wheel, tmp_path):
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=False)
    py = env_dir / "bin" / "python"
    # the dependencies come from this environment's site-packages, added after the new
    # venv's own, where the wheel's pushsim is: that one is found first (asserted below)
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()"
                              "['purelib'])"], capture_output=True, text=True,
                             check=True).stdout.strip()
    Path(purelib, "deps.pth").write_text("".join(f"import site; site.addsitedir({d!r})\n"
                                                 for d in site.getsitepackages()))
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q",
                    "--no-deps", "--no-index", str(wheel)], check=True, capture_output=True)
    work = tmp_path / "empty"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(list(args), cwd=work, env=env, capture_output=True, text=True,
                              check=False, timeout=300)

    for name in ("sim", "planner", "stabilizer"):
        assert run(str(py), "-c", f"import {name}").returncode != 0, name
    where = run(str(py), "-c", "import pushsim; pushsim.run; print(pushsim.__file__)")
    assert where.returncode == 0 and Path(where.stdout.strip()).is_relative_to(env_dir)
    cli = env_dir / "bin" / "pushsim"
    listing = run(str(cli), "scenarios")
    assert listing.returncode == 0 and "paper_fig7" in listing.stdout
    (work / "my.toml").write_text('name = "mine"\nduration = 1.0\n[[push]]\nt = 0.5\n'
                                  'impulse = 2.0\n[expect]\nfall = false\n')
    res = run(str(cli), "run", "./my.toml", "--no-log")  # the whole body: model, planner process
    assert res.returncode == 0, res.stderr[-2000:]
    assert (work / "runs" / "mine" / "summary.json").is_file()
    res = run(str(cli), "run", "lip_backward")  # a built-in scenario by name
    assert res.returncode == 0, res.stderr[-2000:]
    assert (work / "runs" / "lip_backward" / "figures" / "timeseries.png").is_file()
