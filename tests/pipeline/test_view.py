"""``python -m pso_payload.view``: finds the recordings, serves the viewer page and the recordings (with their
blueprint) on 127.0.0.1 only, stops cleanly on Ctrl-C / SIGTERM / the parent's death; in headless Chromium
(Debian's ``chromium`` + Playwright; skipped where either is missing, failed instead under ``CI=true``: .ci/run
installs Chromium) the viewer starts without console errors and reads the recordings from our server, and
opens on the flight or the optimiser with their curves drawn (checked from the screenshot's pixels)."""

from __future__ import annotations

import os
import re
import select
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

from pso_payload.pipeline import config as C
from pso_payload.pipeline import job as J
from pso_payload.pipeline.jobdir import RECORDING, read_summary
from pso_payload.pipeline import view as V

READ = "/rerun.sdk_comms.v1alpha1.MessageProxyService/ReadMessages"  # what the web viewer calls (gRPC-web)


@pytest.fixture(scope="module")
def jobs(tmp_path_factory):
    """A sweep directory with two recorded quick jobs."""
    root = tmp_path_factory.mktemp("view")
    for seed in (0, 1):
        s = J.run_job(C.compose(["experiment=quick", "job.progress=false", f"seed={seed}"]), root / f"seed={seed}")
        assert s.complete, s.error
    return root


def start(args, cwd) -> tuple[subprocess.Popen, dict]:
    """Start the view CLI; wait for its instructions; return the process and the parsed URL and ports."""
    proc = subprocess.Popen([sys.executable, "-m", "pso_payload.view", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)
    out, deadline = "", time.monotonic() + 60
    while "Ctrl-C" not in out and time.monotonic() < deadline and proc.poll() is None:
        if select.select([proc.stdout], [], [], 0.5)[0]:
            out += os.read(proc.stdout.fileno(), 65536).decode()
    if "Ctrl-C" not in out:
        stop(proc, signal.SIGTERM)
        pytest.fail(f"the view command did not start: {out}")
    url = re.search(r"open:\s+(\S+)", out).group(1)
    grpc = urlparse(unquote(url.split("?url=")[1]))
    return proc, {"url": url, "web": urlparse(url).port, "grpc": grpc.port, "text": out}


def rerun_pids(port: int) -> list[int]:
    """Processes whose command line serves on this web port (the rerun child)."""
    pids = []
    for d in Path("/proc").iterdir():
        try:
            cmd = (d / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"--serve-web" in cmd and str(port).encode() in cmd:
            pids.append(int(d.name))
    return pids


def cpu_seconds(pid: int, seconds: float) -> float:
    """CPU time [s] the process used over ``seconds`` of wall time (from /proc/PID/stat)."""
    def ticks():
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return int(fields[11]) + int(fields[12])  # utime + stime

    t0 = ticks()
    time.sleep(seconds)
    return (ticks() - t0) / os.sysconf("SC_CLK_TCK")


def loopback_only(port: int) -> bool:
    """Every listening socket on ``port`` is bound to 127.0.0.1 (from /proc/net/tcp and tcp6)."""
    addrs = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            if state == "0A" and int(local.rsplit(":", 1)[1], 16) == port:  # 0A = LISTEN
                addrs.append(local.rsplit(":", 1)[0])
    return bool(addrs) and all(a == "0100007F" for a in addrs)


def read_stream(port: int, seconds: float = 8.0, enough: int = 1_500_000) -> bytes:
    """Read the gRPC-web stream the viewer reads (an empty ReadMessagesRequest) for a while."""
    req = urllib.request.Request(f"http://127.0.0.1:{port}{READ}", data=b"\x00\x00\x00\x00\x00", method="POST",
                                 headers={"content-type": "application/grpc-web+proto", "x-grpc-web": "1"})
    data = b""
    end = time.monotonic() + seconds
    with urllib.request.urlopen(req, timeout=seconds) as r:
        assert r.status == 200 and r.headers["content-type"].startswith("application/grpc-web")
        try:
            while len(data) < enough and time.monotonic() < end:
                chunk = r.read1(1 << 16)
                if not chunk:
                    break
                data += chunk
        except (TimeoutError, socket.timeout):
            pass
    return data


def stop(proc: subprocess.Popen, sig=signal.SIGINT) -> tuple[int, str]:
    proc.send_signal(sig)
    out, _ = proc.communicate(timeout=20)
    return proc.returncode, out.decode()


# --------------------------------------------------------------------------- finding recordings


def test_find_recordings(jobs, tmp_path):
    both = [jobs / "seed=0" / RECORDING, jobs / "seed=1" / RECORDING]
    assert V.find_recordings([jobs]) == [p.resolve() for p in both]
    assert V.find_recordings([jobs / "seed=1"]) == [both[1].resolve()]
    assert V.find_recordings([both[0], jobs]) == [p.resolve() for p in both]  # no duplicates
    with pytest.raises(V.ViewError, match="no such"):
        V.find_recordings([tmp_path / "nope"])
    with pytest.raises(V.ViewError, match="job.record=false"):
        V.find_recordings([tmp_path])


def test_help_is_plain_text():
    p = subprocess.run([sys.executable, "-m", "pso_payload.view", "--help"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and "View recordings in a browser" in p.stdout
    assert "``" not in p.stdout and "*" not in p.stdout, p.stdout  # no reStructuredText markup


def test_url_and_command_bind_to_localhost():
    assert V.viewer_url(9090, 9876) == "http://localhost:9090/?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A9876%2Fproxy"
    cmd = V.command(9090, 9876)
    assert cmd[cmd.index("--bind") + 1] == "127.0.0.1" and "--serve-web" in cmd
    assert cmd[cmd.index("--web-viewer-port") + 1] == "9090" and cmd[cmd.index("--port") + 1] == "9876"


# --------------------------------------------------------------------------- the server


def test_serves_the_page_and_the_recordings_then_stops_on_ctrl_c(jobs):
    proc, s = start([str(jobs), "--web-port", "0", "--grpc-port", "0"], jobs)
    try:
        assert "serving 2 recording(s)" in s["text"]
        assert f"ssh -N -L {s['web']}:localhost:{s['web']} -L {s['grpc']}:localhost:{s['grpc']}" in s["text"]
        with urllib.request.urlopen(f"http://127.0.0.1:{s['web']}/", timeout=10) as r:
            page = r.read().decode()
        assert r.status == 200 and "re_viewer.js" in page
        with urllib.request.urlopen(f"http://127.0.0.1:{s['web']}/re_viewer.js", timeout=10) as r:
            assert r.status == 200 and len(r.read()) > 10_000
        assert loopback_only(s["web"]) and loopback_only(s["grpc"])
        data = read_stream(s["grpc"])
        for seed in (0, 1):  # both recordings (recording id = config hash), their entities and blueprint tabs
            chash = read_summary(jobs / f"seed={seed}").config_hash
            assert chash.encode() in data, seed
        for text in (b"world/quadrotor", b"world/cable", b"optimiser/fitness", b"Flight", b"Optimiser"):
            assert text in data, text
        pids = rerun_pids(s["web"])
        assert len(pids) == 1
        assert cpu_seconds(pids[0], 2.0) < 0.5, "the rerun server keeps a core busy while idle"
    finally:
        code, out = stop(proc)
    assert code == 0 and "stopped" in out
    assert not rerun_pids(s["web"]), "the rerun process outlived the view command"
    assert not loopback_only(s["web"])  # nothing listens any more


def test_sigterm_and_a_killed_parent_leave_no_process(jobs):
    proc, s = start([str(jobs / "seed=0"), "--web-port", "0", "--grpc-port", "0"], jobs)
    code, _ = stop(proc, signal.SIGTERM)
    assert code == 0 and not rerun_pids(s["web"])
    proc, s = start([str(jobs / "seed=0"), "--web-port", "0", "--grpc-port", "0"], jobs)
    assert rerun_pids(s["web"])
    proc.kill()  # SIGKILL: no handler runs; the child gets SIGTERM from the kernel (PR_SET_PDEATHSIG)
    proc.wait()
    deadline = time.monotonic() + 10
    while rerun_pids(s["web"]) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not rerun_pids(s["web"])


def test_a_port_in_use_is_an_error_naming_it(jobs):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        p = subprocess.run([sys.executable, "-m", "pso_payload.view", str(jobs), "--web-port", str(port),
                            "--grpc-port", "0"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and str(port) in p.stderr and "--web-port" in p.stderr
    p = subprocess.run([sys.executable, "-m", "pso_payload.view", str(jobs / "nope")], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 2 and "no such" in p.stderr


# --------------------------------------------------------------------------- a real browser


def chromium() -> str | None:
    return os.environ.get("PSO_PAYLOAD_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")


def missing(what: str):
    """Skip the browser test where ``what`` is missing; under CI (``CI=true``) fail it: CI must test the viewer."""
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"{what}, and CI=true: the viewer must be tested in CI (.ci/run installs Debian's chromium)")
    pytest.skip(what)


@pytest.fixture(scope="module")
def browser():
    """(Playwright's sync API, the Chromium executable); set up before ``jobs``, so a missing one costs nothing."""
    try:
        from playwright import sync_api
    except ImportError:
        missing("Playwright not installed (pip install playwright)")
    exe = chromium()
    if not exe:
        missing("no Chromium (apt-get install chromium, or set PSO_PAYLOAD_CHROMIUM)")
    return sync_api, exe


@pytest.mark.parametrize("ci, outcome", [("true", "1 error"), ("", "1 skipped")])  # error: in the fixture, exit 1
def test_the_browser_test_fails_under_ci_where_chromium_is_missing(tmp_path, ci, outcome):
    env = {k: v for k, v in os.environ.items() if k not in ("PSO_PAYLOAD_CHROMIUM", "CI")}
    env.update(CI=ci, PATH=os.path.dirname(sys.executable))  # no chromium on this PATH
    p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                        f"{__file__}::test_the_viewer_starts_in_headless_chromium"], env=env, cwd=tmp_path,
                       capture_output=True, text=True, timeout=300)
    assert outcome in p.stdout and p.returncode == (1 if ci else 0), p.stdout[-2000:]
    assert "no Chromium" in p.stdout and ("CI=true" in p.stdout) == (ci == "true"), p.stdout[-2000:]


def test_the_viewer_starts_in_headless_chromium(browser, jobs):
    sync_api, exe = browser
    proc, s = start([str(jobs), "--web-port", "0", "--grpc-port", "0"], jobs)
    errors, console, external, reads = [], [], [], []
    try:
        with sync_api.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=exe, args=["--no-sandbox", "--enable-unsafe-swiftshader"])
            page = browser.new_page(viewport={"width": 1280, "height": 800})

            def route(r):  # nothing leaves the machine: the viewer's telemetry, fonts and version check get 204
                if urlparse(r.request.url).hostname in ("127.0.0.1", "localhost"):
                    r.continue_()
                else:
                    external.append(r.request.url)
                    r.fulfill(status=204, body="")

            page.route("**/*", route)
            page.on("console", lambda m: console.append((m.type, m.text)))
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("response", lambda r: reads.append(r.status) if r.url.endswith(READ) else None)
            page.goto(s["url"])
            connected = f"port: {s['grpc']}"
            deadline = time.monotonic() + 90
            while time.monotonic() < deadline and not (reads and any("Streaming messages from gRPC" in t and connected
                                                                     in t for _, t in console)):
                page.wait_for_timeout(250)
            page.wait_for_timeout(2000)  # errors while it loads the recordings would show up here
            browser.close()
    finally:
        stop(proc)
    assert reads and all(code == 200 for code in reads), "the viewer did not read the recordings from our server"
    assert any("Streaming messages from gRPC" in t for _, t in console)
    assert not errors, errors
    bad = [t for kind, t in console if kind == "error"]
    assert not bad, (bad[:5], external)


VIEWPORT = (210, 45, 1270, 765)  # x0, y0, x1, y1 [px] of a 1280 x 800 page: right of the Sources panel, above time


def colour_pixels(png: bytes, box, colour, tol: int = 40) -> int:
    """How many pixels inside ``box`` (x0, y0, x1, y1) are within ``tol`` of ``colour`` in every channel."""
    import io

    import numpy as np
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
    x0, y0, x1, y1 = box
    return int((np.abs(img[y0:y1, x0:x1] - np.array(colour)) <= tol).all(axis=2).sum())


def regions() -> dict[str, tuple]:
    """Where each view sits in the viewport (the blueprints' shares): the flight's 3-D view on the left 3/5, its
    time series on the right; the optimiser's log10 J plot top left (the first of three), the swarm on the right."""
    x0, y0, x1, y1 = VIEWPORT
    w, h = x1 - x0, y1 - y0
    return {"flight_3d": (x0, y0, x0 + int(0.58 * w), y1), "flight_series": (x0 + int(0.62 * w), y0, x1, y1),
            "fitness": (x0, y0, x0 + int(0.48 * w), y0 + int(h / 3)), "swarm": (x0 + int(0.52 * w), y0, x1, y1)}


def wait_for_pixels(page, checks: dict, seconds: float = 240.0) -> tuple[bytes, dict]:
    """Screenshots (CDP: Playwright's own waits for web fonts the page cannot load offline) every 2 s until every
    check (name -> (region, colour, minimum count)) passes or time runs out; the last PNG and the counts."""
    import base64

    cdp = page.context.new_cdp_session(page)
    deadline = time.monotonic() + seconds
    while True:
        png = base64.b64decode(cdp.send("Page.captureScreenshot", {"format": "png"})["data"])
        counts = {k: colour_pixels(png, regions()[r], c) for k, (r, c, _) in checks.items()}
        if all(counts[k] >= m for k, (_, _, m) in checks.items()) or time.monotonic() > deadline:
            return png, counts
        page.wait_for_timeout(2000)


@pytest.mark.parametrize("open_on", ["optimiser", "flight"])
def test_each_recording_opens_on_its_timeline_and_shows_its_curves(browser, jobs, open_on, tmp_path):
    """A real job's recording in headless Chromium, opened (``--open``) on the optimiser or the flight, without a
    click: the log10 J plot has its global best (red) and iteration best (green) curves and the swarm view shows
    the best point, or the flight's 3-D view shows the quadrotor's (blue) and payload's (orange) paths and the
    distance plot both curves. No timeline is switched by hand: each recording's blueprint sets its own."""
    from pso_payload.pipeline.recording_layout import COLOURS

    sync_api, exe = browser
    checks = ({"gbest": ("fitness", COLOURS["gbest"], 60), "iteration best": ("fitness", COLOURS["iteration_best"], 60),
               "swarm best": ("swarm", COLOURS["gbest"], 20)} if open_on == "optimiser" else
              {"quadrotor path": ("flight_3d", COLOURS["quadrotor"], 30), "payload path": ("flight_3d",
               COLOURS["payload"], 30), "distance curves": ("flight_series", COLOURS["payload"], 30)})
    proc, s = start([str(jobs / "seed=0"), "--web-port", "0", "--grpc-port", "0", "--open", open_on], jobs)
    try:
        with sync_api.sync_playwright() as pw:
            chrome = pw.chromium.launch(executable_path=exe, args=["--no-sandbox", "--enable-unsafe-swiftshader"])
            page = chrome.new_page(viewport={"width": 1280, "height": 800})
            page.route("**/*", lambda r: r.continue_() if urlparse(r.request.url).hostname in ("127.0.0.1",
                                                                                                "localhost")
                       else r.fulfill(status=204, body=""))
            page.goto(s["url"])
            png, counts = wait_for_pixels(page, checks)
            chrome.close()
    finally:
        stop(proc)
    shot = tmp_path / f"{open_on}.png"
    shot.write_bytes(png)
    short = {k: counts[k] for k, (_, _, m) in checks.items() if counts[k] < m}
    assert not short, f"too few pixels of the curves ({short}; needed {[(k, m) for k, (_, _, m) in checks.items()]}): " \
                      f"see {shot}"


def test_ctrl_c_stops_it_even_when_started_with_sigint_ignored(jobs):
    """A background job of a non-interactive shell inherits SIGINT ignored; Ctrl-C (SIGINT) must still stop it."""
    import sys as _sys

    ignore = "import signal, runpy, sys; signal.signal(signal.SIGINT, signal.SIG_IGN); " \
             "sys.argv = ['pso_payload.view'] + sys.argv[1:]; runpy.run_module('pso_payload.view', run_name='__main__')"
    proc = subprocess.Popen([_sys.executable, "-c", ignore, str(jobs / "seed=0"), "--web-port", "0", "--grpc-port",
                             "0"], cwd=jobs, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    out, deadline = "", time.monotonic() + 60
    while "Ctrl-C" not in out and time.monotonic() < deadline and proc.poll() is None:
        if select.select([proc.stdout], [], [], 0.5)[0]:
            out += os.read(proc.stdout.fileno(), 65536).decode()
    assert "Ctrl-C" in out, out
    web = urlparse(re.search(r"open:\s+(\S+)", out).group(1)).port
    code, text = stop(proc)  # SIGINT
    assert code == 0 and "stopped" in text and not rerun_pids(web)
