"""View recordings in a browser: ``python -m pso_payload.view DIR|FILE.rrd ... [--web-port N] [--grpc-port N]``.

Serves every ``recording.rrd`` under the given job or sweep directories (or the given .rrd files)
with the web viewer that ships inside the rerun wheel, with the blueprints the pipeline saves them
with (``recording_layout``: each job is two recordings, its flight on ``sim_time`` and its optimiser
on ``iteration``, each opening on its own timeline). ``rerun --serve-web`` runs as a child
process without files, and this process sends it the recordings' chunks over gRPC (rerun's CLI
keeps a core busy for as long as it serves files it loaded itself; fed this way it idles). Two
servers, both bound to 127.0.0.1 only:

* the web viewer page over HTTP on ``--web-port`` (default 9090, rerun's default);
* the recordings over gRPC (gRPC-web, what the page reads) on ``--grpc-port`` (default 9876).

Open the printed URL in a browser on the same machine. From another machine, forward both
ports over SSH (``ssh -N -L 9090:localhost:9090 -L 9876:localhost:9876 user@host``) and open the
same URL there: the page asks for the recordings at ``localhost:<grpc port>``, so both ports
must keep their numbers on your side. Ctrl-C (or SIGTERM) stops the server; the rerun process
is ended with it (it also dies if this process is killed).
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from urllib.parse import quote

from .jobdir import RECORDING, iter_jobs
from .lifetime import TerminationRequested

WEB_PORT = 9090  # rerun's defaults
GRPC_PORT = 9876
HOST = "127.0.0.1"


class ViewError(RuntimeError):
    """Nothing to serve, no rerun binary, or the server did not start; the message says which."""


def find_recordings(paths) -> list[Path]:
    """Every recording of a complete job under ``paths`` (job or sweep directories: jobdir.iter_jobs), and the
    given .rrd files; sorted per directory, no duplicates."""
    found: list[Path] = []
    for p in map(Path, paths):
        if p.is_file() and p.suffix == ".rrd":
            found.append(p.resolve())
        elif p.is_dir():
            found += [rec.dir / RECORDING for rec in iter_jobs([p]) if rec.complete and (rec.dir / RECORDING).is_file()]
        else:
            raise ViewError(f"no such job or sweep directory or .rrd file: {p}")
    found = list(dict.fromkeys(found))
    if not found:
        raise ViewError(f"no {RECORDING} of a complete job under {', '.join(map(str, paths))} (jobs run with "
                        "job.record=false have none; `python -m pso_payload.runs` names incomplete and damaged jobs)")
    return found


def rerun_binary() -> str:
    """The rerun CLI of this interpreter's rerun-sdk (``RERUN_CLI_PATH`` overrides, as in ``python -m rerun``)."""
    if os.environ.get("RERUN_CLI_PATH"):
        return os.environ["RERUN_CLI_PATH"]
    try:
        import rerun_cli
    except ImportError:
        raise ViewError("rerun-sdk (rerun_cli) is not installed: pip install 'rerun-sdk>=0.41,<0.42'") from None
    exe = Path(rerun_cli.__file__).parent / ("rerun.exe" if sys.platform.startswith("win") else "rerun")
    if not exe.is_file():
        raise ViewError(f"the rerun binary is missing at {exe}")
    return str(exe)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((HOST, 0))
        return int(s.getsockname()[1])


def viewer_url(web_port: int, grpc_port: int, host: str = "localhost") -> str:
    """The page, told where to read the recordings (rerun's ``?url=rerun+http://HOST:PORT/proxy``)."""
    return f"http://{host}:{web_port}/?url=" + quote(f"rerun+http://{host}:{grpc_port}/proxy", safe="")


def command(web_port: int, grpc_port: int) -> list[str]:
    return [rerun_binary(), "--serve-web", "--bind", HOST, "--web-viewer-port", str(web_port), "--port",
            str(grpc_port)]


OPEN_ON = ("flight", "optimiser")  # --open: which recording the viewer shows first (it shows the last one sent)


def send_recordings(recordings: list[Path], grpc_port: int, open_on: str = "flight") -> int:
    """Send every recording store of the files to the server, each with its application's blueprint (the flight's
    on ``sim_time``, the optimiser's on ``iteration``: pipeline/recording_layout.py), its cameras framing the first
    file's points (rerun keeps one blueprint per application id); returns how many stores were sent.

    The web viewer shows the recording it received last: every file's stores go in the order that
    puts ``open_on``'s (the last file's) last."""
    import rerun as rr

    from .recording_layout import FLIGHT_APP, OPTIMISER_APP, blueprint_for, scene_points

    if open_on not in OPEN_ON:
        raise ViewError(f"--open {open_on!r}: allowed values are {', '.join(OPEN_ON)}")
    last = FLIGHT_APP if open_on == "flight" else OPTIMISER_APP

    url = f"rerun+http://{HOST}:{grpc_port}/proxy"
    sent, laid_out = 0, set()
    for path in recordings:
        try:
            reader = rr.chunk.RrdReader(str(path))
            stores = reader.recordings()
            points = scene_points(path)
        except Exception as exc:  # noqa: BLE001 (rerun raises several types for a damaged or foreign file)
            raise ViewError(f"cannot read {path}: {exc}") from None
        for store in sorted(stores, key=lambda st: st.application_id == last):  # stable: others keep their order
            app = store.application_id
            try:
                bp = None if app in laid_out else blueprint_for(app, points.get(app))
            except ValueError:  # a recording this pipeline did not write: rerun's own layout
                bp = None
            laid_out.add(app)
            rec = rr.RecordingStream(app, recording_id=store.recording_id, send_properties=False)
            rec.connect_grpc(url, default_blueprint=bp)
            rr.send_chunks(reader.stream(store=store), recording=rec)
            rec.flush(timeout_sec=60)
            rec.disconnect()
            sent += 1
    return sent


def _die_with_parent() -> None:  # runs in the child before exec (Linux): SIGTERM when this process dies
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


class Server:
    """The rerun web-viewer server as a child process (its own process group); a context manager."""

    def __init__(self, recordings: list[Path], web_port: int = WEB_PORT, grpc_port: int = GRPC_PORT,
                 open_on: str = "flight"):
        self.recordings = recordings
        self.open_on = open_on
        self.web_port = web_port or free_port()
        self.grpc_port = grpc_port or free_port()
        self.proc: subprocess.Popen | None = None
        self.sent = 0

    @property
    def url(self) -> str:
        return viewer_url(self.web_port, self.grpc_port)

    def start(self, timeout: float = 30.0) -> "Server":
        env = {**os.environ, "RUST_LOG": os.environ.get("RUST_LOG", "warn")}
        self.proc = subprocess.Popen(command(self.web_port, self.grpc_port), env=env,
                                     stdin=subprocess.DEVNULL, start_new_session=True,
                                     preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise ViewError(f"rerun exited with status {self.proc.returncode} (is port {self.web_port} or "
                                f"{self.grpc_port} in use? choose others with --web-port / --grpc-port)")
            if _listening(self.grpc_port) and _page_served(self.web_port):
                try:
                    self.sent = send_recordings(self.recordings, self.grpc_port, self.open_on)
                except BaseException:
                    self.stop()
                    raise
                return self
            time.sleep(0.1)
        self.stop()
        raise ViewError(f"the rerun web viewer did not start within {timeout:.0f} s")

    def stop(self, timeout: float = 5.0) -> None:
        """End the rerun process (SIGTERM, then SIGKILL) and reap it."""
        if self.proc is None or self.proc.poll() is not None:
            return
        for sig in (signal.SIGTERM, signal.SIGKILL):
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(timeout)
                break
            except subprocess.TimeoutExpired:
                continue
        self.proc.wait()

    def __enter__(self) -> "Server":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def _listening(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.settimeout(0.5)
        return s.connect_ex((HOST, port)) == 0


def _page_served(port: int) -> bool:
    try:
        with urllib.request.urlopen(f"http://{HOST}:{port}/", timeout=2) as r:
            return r.status == 200
    except OSError:
        return False


def instructions(server: Server) -> str:
    w, g = server.web_port, server.grpc_port
    n = len(server.recordings)
    listed = "\n".join(f"  {p}" for p in server.recordings[:10]) + (f"\n  ... ({n - 10} more)" if n > 10 else "")
    return (f"serving {n} recording(s) with rerun's web viewer (bound to {HOST}):\n{listed}\n\n"
            f"open:  {server.url}\n"
            f"ports: {w} (web viewer page, HTTP), {g} (recordings, gRPC-web)\n"
            f"from another machine: ssh -N -L {w}:localhost:{w} -L {g}:localhost:{g} USER@THIS_HOST\n"
            f"       then open the same URL in your browser\n"
            "Ctrl-C stops the server.")


DESCRIPTION = ("View recordings in a browser: serves every recording.rrd under the given job or sweep directories "
               "(or the given .rrd files) with rerun's web viewer, bound to 127.0.0.1, and prints the URL to open. "
               "Ctrl-C stops it.")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pso_payload.view", description=DESCRIPTION,
                                 epilog="Ports and SSH tunnels: see docs/pipeline.md (Viewing recordings).")
    ap.add_argument("paths", nargs="+", help="job or sweep directories (recording.rrd found recursively) or .rrd files")
    ap.add_argument("--web-port", type=int, default=WEB_PORT, help=f"HTTP port of the viewer page (default {WEB_PORT}; "
                    "0 = a free one)")
    ap.add_argument("--grpc-port", type=int, default=GRPC_PORT, help=f"gRPC port of the recordings (default "
                    f"{GRPC_PORT}; 0 = a free one)")
    ap.add_argument("--open", choices=OPEN_ON, default="flight", help="the recording the viewer shows first: the "
                    "flight (timeline sim_time, default) or the optimiser (timeline iteration); the other is one click "
                    "away in the Sources panel")
    a = ap.parse_args(argv)

    def on_term(signum, frame):  # SIGTERM stops as cleanly as Ctrl-C (and exits 0, never by SIGINT: lifetime.py)
        raise TerminationRequested

    old = signal.signal(signal.SIGTERM, on_term)
    # Ctrl-C stops the server even when this process was started with SIGINT ignored (a background job of a
    # non-interactive shell inherits SIG_IGN, and Python then installs no KeyboardInterrupt handler)
    old_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    server = None
    try:
        server = Server(find_recordings(a.paths), a.web_port, a.grpc_port, a.open).start()
        print(instructions(server), flush=True)
        code = server.proc.wait()
        print(f"pso_payload.view: rerun exited with status {code}", file=sys.stderr)
        return code or 1
    except ViewError as exc:
        print(f"pso_payload.view: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\npso_payload.view: stopped", flush=True)
        return 0
    finally:
        if server is not None:
            server.stop()
        signal.signal(signal.SIGTERM, old)
        signal.signal(signal.SIGINT, old_int)


if __name__ == "__main__":
    raise SystemExit(main())
