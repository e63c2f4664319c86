"""``pushsim view RUN_DIR --web``: a run's Rerun log in the web viewer, served from here.

For a machine with no display (a remote machine, a container, a cluster node). Rerun's
own server (``rerun --serve-web``, from rerun-sdk) hosts the web viewer over HTTP and
the recording over gRPC, and any browser that reaches both ports opens it:

* on this machine: the printed URL;
* from another one, through SSH: forward both ports
  (``ssh -L 9090:localhost:9090 -L 9876:localhost:9876 HOST``) and open the same URL;
* on a network you trust: ``--bind 0.0.0.0`` listens on every interface, and the URL
  names this machine.

The viewer loads the whole recording with its blueprint (the 3-D view beside the plots,
:mod:`pushsim.sim.outputs.rerun_log`); nothing is written anywhere.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from urllib.parse import quote

WEB_PORT, GRPC_PORT = 9090, 9876  # Rerun's defaults
READY_TIMEOUT = 60.0  # [s] for the server to answer on both ports (a loaded CI machine)
STOP_TIMEOUT = 5.0  # [s] after a terminate, before a kill


class ServeError(RuntimeError):
    """The viewer could not be served (the message says why)."""


def free_port(bind: str = "127.0.0.1") -> int:
    """A TCP port free on ``bind`` now (the system's choice)."""
    with socket.socket(_family(bind), socket.SOCK_STREAM) as s:
        s.bind((bind, 0))
        return int(s.getsockname()[1])


def port_in_use(bind: str, port: int) -> bool:
    """Whether something already listens on ``port`` at ``bind``."""
    with socket.socket(_family(bind), socket.SOCK_STREAM) as s:
        try:
            s.bind((bind, port))
        except OSError:
            return True
    return False


def viewer_url(host: str, web_port: int, grpc_port: int) -> str:
    """The page that opens the web viewer connected to the recording's gRPC server."""
    return f"http://{host}:{web_port}/?url=" + quote(f"rerun+http://{host}:{grpc_port}/relay",
                                                      safe="")


def _rerun_executable() -> str | None:
    """The rerun binary that rerun-sdk ships, else a ``rerun`` next to Python or on PATH.

    The binary itself rather than rerun-sdk's Python wrapper, one process fewer between
    pushsim and the server.
    """
    try:
        import rerun_cli
    except ImportError:  # pragma: no cover - rerun-sdk always brings it
        pass
    else:
        binary = Path(rerun_cli.__file__).parent / "rerun"
        if binary.is_file() and os.access(binary, os.X_OK):
            return str(binary)
    return shutil.which("rerun", path=str(Path(sys.executable).parent)) or \
        shutil.which("rerun")


def _family(bind: str) -> socket.AddressFamily:
    return socket.AF_INET6 if ":" in bind else socket.AF_INET


def _answers(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=0.5):
            return True
    except OSError:
        return False


class WebViewer:
    """``rerun --serve-web`` on one recording, as a context manager.

    Args:
        rrd: The recording (a run folder's ``run.rrd``).
        web_port: HTTP port of the viewer page (0: a free one).
        grpc_port: gRPC port of the recording (0: a free one).
        bind: Address to listen on (``127.0.0.1``: this machine only).

    Raises:
        ServeError: ``bind`` is not an address of this machine.
    """

    def __init__(self, rrd: Path, web_port: int = WEB_PORT, grpc_port: int = GRPC_PORT,
                 bind: str = "127.0.0.1"):
        try:
            with socket.socket(_family(bind), socket.SOCK_STREAM) as s:
                s.bind((bind, 0))
        except OSError as exc:
            raise ServeError(f"--bind {bind}: not an address to listen on here "
                             f"({exc.strerror or exc})") from None
        self.rrd, self.bind = Path(rrd), bind
        self.web_port = web_port or free_port(bind)
        self.grpc_port = grpc_port or free_port(bind)
        wildcard = bind in ("0.0.0.0", "::")
        self.host = socket.gethostname() if wildcard else ("[::1]" if bind == "::1" else bind)
        self._local = "127.0.0.1" if wildcard or bind == "localhost" else bind.strip("[]")
        self._proc: subprocess.Popen | None = None
        self._log = tempfile.TemporaryFile()

    @property
    def url(self) -> str:
        """What to open in a browser."""
        return viewer_url(self.host, self.web_port, self.grpc_port)

    def start(self) -> str:
        """Start the server and wait until both ports answer; returns :attr:`url`.

        Raises:
            ServeError: A port already taken, no ``rerun`` executable, or the server
                exited or did not answer within READY_TIMEOUT (with its last output).
        """
        for name, port in (("--port", self.web_port), ("--grpc-port", self.grpc_port)):
            if port_in_use(self.bind, port):
                raise ServeError(f"port {port} on {self.bind} is taken ({name}); pass "
                                 f"another, or 0 for a free one")
        exe = _rerun_executable()
        if exe is None:
            raise ServeError("no `rerun` executable next to this Python or on PATH "
                             "(it comes with rerun-sdk)")
        # its own process group: stop() ends the server and anything it started, and a
        # Ctrl-C in the terminal reaches only pushsim, which then stops it
        self._proc = subprocess.Popen(
            [exe, "--serve-web", "--web-viewer-port", str(self.web_port),
             "--port", str(self.grpc_port), "--bind", self.bind, str(self.rrd)],
            stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT,
            start_new_session=True)
        deadline = time.monotonic() + READY_TIMEOUT
        while not (_answers(self._local, self.web_port) and
                   _answers(self._local, self.grpc_port)):
            if self._proc.poll() is not None:
                raise ServeError(f"rerun exited with code {self._proc.returncode}:\n"
                                 f"{self.output()}")
            if time.monotonic() > deadline:
                self.stop()
                raise ServeError(f"rerun did not answer on ports {self.web_port} and "
                                 f"{self.grpc_port} within {READY_TIMEOUT:.0f} s:\n"
                                 f"{self.output()}")
            time.sleep(0.1)
        return self.url

    def wait(self) -> int:
        """Block until the server exits (Ctrl-C raises KeyboardInterrupt); its exit code."""
        assert self._proc is not None, "start() first"
        return self._proc.wait()

    def stop(self) -> None:
        """Terminate the server (a kill after STOP_TIMEOUT) and wait for it."""
        proc = self._proc
        if proc is None:
            return
        for sig in (signal.SIGTERM, signal.SIGKILL):
            with contextlib.suppress(ProcessLookupError):  # the group is gone already
                os.killpg(proc.pid, sig)
            try:
                proc.wait(STOP_TIMEOUT)
                break
            except subprocess.TimeoutExpired:
                continue

    @property
    def running(self) -> bool:
        """Whether the server process is alive."""
        return self._proc is not None and self._proc.poll() is None

    def output(self, lines: int = 20) -> str:
        """The server's last ``lines`` lines of output."""
        self._log.seek(0)
        text = self._log.read().decode(errors="replace")
        return "\n".join(text.splitlines()[-lines:])

    def __enter__(self) -> WebViewer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
        self._log.close()
