"""``pushsim view RUN_DIR``: the Rerun viewer on a run, native or in a browser (``--web``)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from pushsim.sim.cli.common import (
    EXIT_NOT_HERE,
    EXIT_OK,
    BadInput,
    console,
    err,
    port,
)
from pushsim.sim.outputs.folder import incomplete


def cmd_view(args: argparse.Namespace) -> int:
    """Open the Rerun viewer on a run folder's run.rrd, or serve the web viewer (--web)."""
    import shutil
    import subprocess

    path = Path(args.run_dir)
    if path.is_dir() and incomplete(path):
        raise BadInput([f"{path}: an incomplete run (run.incomplete: interrupted, "
                        "failed or still running); run the scenario again"])
    rrd = path / "run.rrd" if path.is_dir() else path
    if not rrd.is_file():
        raise BadInput([f"{rrd}: no such file (runs write run.rrd unless --no-log)"])
    if args.web:
        return _serve_web(rrd, args)
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        err.print(f"no display here: serve the web viewer instead, `pushsim view "
                  f"{args.run_dir} --web`, and open the URL it prints (from another "
                  f"machine: through SSH port forwarding, see `pushsim view --help`)")
        return EXIT_NOT_HERE
    exe = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
    return subprocess.call([exe, str(rrd)])


def _serve_web(rrd: Path, args: argparse.Namespace) -> int:
    """``pushsim view --web``: serve until Ctrl-C (pushsim.sim.outputs.webview)."""
    from pushsim.sim.outputs.webview import ServeError, WebViewer

    try:
        viewer = WebViewer(rrd, args.port, args.grpc_port, args.bind)
        viewer.start()
    except ServeError as exc:
        raise BadInput([f"view --web: {exc}"]) from None
    console.print(f"serving {rrd} (Rerun web viewer, port {viewer.web_port}; recording, "
                  f"port {viewer.grpc_port})")
    console.print(f"open {viewer.url}", soft_wrap=True, markup=False)
    if args.bind in ("127.0.0.1", "localhost", "::1"):
        console.print(f"from another machine: ssh -L {viewer.web_port}:localhost:"
                      f"{viewer.web_port} -L {viewer.grpc_port}:localhost:{viewer.grpc_port} "
                      f"THIS_HOST, then open the same URL there", soft_wrap=True, markup=False)
    console.print("Ctrl-C stops", markup=False)
    try:
        code = viewer.wait()
    except KeyboardInterrupt:
        code = None
    finally:
        viewer.stop()
    if code is not None:  # it stopped by itself
        err.print(f"the viewer's server exited with code {code}:\n{viewer.output()}",
                  markup=False)
        return EXIT_NOT_HERE
    console.print("stopped")
    return EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``view`` subcommand's options."""
    p = sub.add_parser(
        "view", help="open the Rerun viewer on a run (--web: in a browser, no display needed)",
        description="Open the Rerun viewer on a run folder's run.rrd. Without a display "
        "(a remote machine, a container, a cluster node), --web serves the Rerun web "
        "viewer from here and prints the URL to open; from another machine, forward both "
        "ports through SSH (ssh -L 9090:localhost:9090 -L 9876:localhost:9876 HOST) and "
        "open the same URL, or listen on every interface with --bind 0.0.0.0 on a network "
        "you trust. Ctrl-C stops it.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run folder, or its run.rrd")
    p.add_argument("--web", action="store_true",
                   help="serve the web viewer instead of opening the native one")
    p.add_argument("--port", type=port, default=9090, metavar="PORT",
                   help="--web: HTTP port of the viewer page (default 9090; 0: a free one)")
    p.add_argument("--grpc-port", type=port, default=9876, metavar="PORT",
                   help="--web: port the recording streams from (default 9876; 0: a free "
                   "one)")
    p.add_argument("--bind", default="127.0.0.1", metavar="ADDRESS",
                   help="--web: address to listen on (default 127.0.0.1, this machine "
                   "only; 0.0.0.0: every interface)")
    p.set_defaults(func=cmd_view)
