"""The viewer in a real browser, its sockets, its cleanup and its bad-input handling.

Browser tests load the static HTML file and the live URL in headless Chromium (software
WebGL) and take screenshots after two virtual-time budgets: both must show pixels of the
link's blue, and the two must differ (the animation plays). They are skipped when
``/usr/bin/chromium`` is absent (Debian: ``apt-get install -y chromium``).
"""

from __future__ import annotations

import argparse
import base64
import importlib.metadata
import ipaddress
import json
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import umsgpack
from PIL import Image

import umsctl.viz.server as server
from umsctl.exceptions import ViewerError
from umsctl.paper import tip_coordinates
from umsctl.plant import load_plant
from umsctl.viz import ViewerWarning, animate, start_viewer, write_html
from umsctl.viz.cli import add_playback_arguments, load_plant_for_view, playback_command

CHROMIUM = Path("/usr/bin/chromium")
needs_chromium = pytest.mark.skipif(not CHROMIUM.exists(),
                                    reason="/usr/bin/chromium absent (apt-get install -y chromium)")


#: Seconds any viewer test may take before it fails (instead of hanging a CI job for ever).
TEST_TIMEOUT = 120


@pytest.fixture(autouse=True)
def _fail_instead_of_hanging():
    """SIGALRM guard (no pytest-timeout dependency): a test that outlives TEST_TIMEOUT raises
    TimeoutError in the main thread, where every viewer test waits."""
    def expire(signum, frame):
        raise TimeoutError(f"viewer test still running after {TEST_TIMEOUT} s")
    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(TEST_TIMEOUT)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


# -- helpers ---------------------------------------------------------------------------------
def screenshot(url: str, budget_ms: int, out: Path) -> np.ndarray:
    """RGB pixels (H, W, 3) of ``url`` after ``budget_ms`` of virtual time in headless Chromium."""
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run([str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu",
                        "--disable-background-networking", "--disable-component-update",
                        "--disable-sync", "--no-first-run", "--disable-dev-shm-usage",
                        f"--user-data-dir={profile}", "--window-size=1024,768",
                        f"--virtual-time-budget={budget_ms}", f"--screenshot={out}", url],
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=60, check=True)
    return np.asarray(Image.open(out).convert("RGB")).astype(int)


def link_pixels(rgb: np.ndarray) -> np.ndarray:
    """Mask of the link's blue (URDF rgba 0.15 0.45 0.85, shaded): strongly blue pixels.
    The background is light grey, rotor orange, payload red, trace magenta, text black."""
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return (b > r + 80) & (b > g + 40)


def assert_plays(first: np.ndarray, second: np.ndarray) -> None:
    a, b = link_pixels(first), link_pixels(second)
    assert a.sum() > 300 and b.sum() > 300, (a.sum(), b.sum())
    assert (a ^ b).sum() > 200, "the two frames show the link at the same place"


def synthetic_runs(plant, n_runs: int = 1):
    """Runs (label, t, q) in the plant's coordinates: the link swings by a quarter turn in 4 s
    while vibrating in its first two modes (millimetres)."""
    runs = []
    t = np.linspace(0.0, 4.0, 201)
    for i in range(n_runs):
        th = 0.25 * np.pi * (1 - np.cos(np.pi * t / 4.0)) + 0.8 * i
        q = np.zeros((t.size, 4))
        q[:, 0] = q[:, 1] = th
        q[:, 2] = 1e-3 * (1 + i) * np.sin(2 * np.pi * 1.5 * t)
        q[:, 3] = 2e-4 * np.sin(2 * np.pi * 6.0 * t)
        runs.append((["PD", "LQR", "SMC"][i], t, q))
    return runs


def scene_commands(page: str) -> list[dict]:
    """The meshcat commands embedded in a static HTML page (base64 msgpack)."""
    blobs = re.findall(r'data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"', page)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def listening_sockets(pid: int) -> list[tuple[str, int]]:
    """(address, port) of every TCP socket in LISTEN state owned by the process ``pid``."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = []
    for table, width in (("/proc/net/tcp", 4), ("/proc/net/tcp6", 16)):
        with open(table) as f:
            next(f)
            for line in f:
                cols = line.split()
                if cols[3] != "0A" or cols[9] not in inodes:   # 0A = LISTEN
                    continue
                hex_addr, hex_port = cols[1].split(":")
                raw = bytes.fromhex(hex_addr)
                # /proc prints each 32-bit word in host (little-endian) byte order.
                raw = b"".join(raw[i:i + 4][::-1] for i in range(0, width, 4))
                found.append((str(ipaddress.ip_address(raw)), int(hex_port, 16)))
    return found


def process_gone(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")   # zombie: exited
    except FileNotFoundError:
        return True


def wait_until(predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return predicate()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def plant():
    return load_plant("sflfjm")


@pytest.fixture(scope="module")
def double_pendulum_urdf() -> Path:
    share = importlib.metadata.distribution("example-robot-data").locate_file("cmeel.prefix/share")
    return Path(share) / "example-robot-data/robots/double_pendulum_description/urdf/double_pendulum.urdf"


# -- in the browser --------------------------------------------------------------------------
@needs_chromium
def test_static_html_plays_offline(plant, tmp_path):
    """Two controllers side by side, given in the paper's design coordinates."""
    design = tip_coordinates(plant)
    runs = [(label, t, q @ np.linalg.inv(design.T).T) for label, t, q in synthetic_runs(plant, 2)]
    path = tmp_path / "runs.html"
    info = write_html(path, design, runs)
    assert info.labels == ("PD", "LQR") and info.deflection_scale == 10.0
    text = path.read_text()
    assert "127.0.0.1" not in text and "viewer.connect" not in text   # no server needed
    assert "deflection drawn &times;10" in text
    assert not list(tmp_path.glob(".*.tmp"))        # the atomic write left no temporary
    first = screenshot(path.as_uri(), 800, tmp_path / "a.png")
    second = screenshot(path.as_uri(), 3200, tmp_path / "b.png")
    assert_plays(first, second)


def test_html_starts_no_server_and_matches_the_live_scene(plant, tmp_path, monkeypatch):
    """--html builds the page in-process: the same scene commands (type, path, animation
    clips) as the live server's export, with no process started and no port (7000 busy)."""
    runs = synthetic_runs(plant, 2)
    with start_viewer() as viewer:                     # the server's own export, for reference
        with animate(plant, runs, viewer=viewer) as playback:
            live = scene_commands(playback.viewer.static_html())

    def no_server(*args, **kwargs):
        raise AssertionError("write_html started a process")
    monkeypatch.setattr(server.subprocess, "Popen", no_server)
    with socket.socket() as busy:                       # the default port is taken
        busy.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            busy.bind(("127.0.0.1", server.DEFAULT_PORT))
            busy.listen()
        except OSError:
            pass                                        # already taken by someone else: also fine
        write_html(tmp_path / "offline.html", plant, runs)
    offline = scene_commands((tmp_path / "offline.html").read_text())

    def shape(commands):
        return [(c["type"], c.get("path"), len(c.get("animations", []))) for c in commands]
    assert len(offline) > 20 and shape(offline) == shape(live)


@needs_chromium
def test_live_url_plays(plant, tmp_path):
    with start_viewer() as viewer:
        playback = animate(plant, synthetic_runs(plant), viewer=viewer)
        assert playback.animation is not None and playback.info.n_frames == 241
        # Under CPU load the server's websocket can deliver the animation after Chromium's virtual
        # time is spent (both frames then show the first pose): the pair is taken up to 3 times.
        for _ in range(3):
            first = screenshot(viewer.url, 800, tmp_path / "a.png")
            second = screenshot(viewer.url, 3200, tmp_path / "b.png")
            if (link_pixels(first) ^ link_pixels(second)).sum() > 200:
                break
    assert_plays(first, second)


@needs_chromium
def test_playback_command_serves_until_a_browser_has_the_scene(plant, tmp_path, capsys):
    """``simulate --view`` without --keep-open: serve, wait for the browser, then stop."""
    parser = argparse.ArgumentParser()
    add_playback_arguments(parser)
    port = free_port()
    args = parser.parse_args(["--view", "--port", str(port)])
    record: dict = {}
    worker = threading.Thread(target=lambda: record.update(
        playback_command(plant, synthetic_runs(plant), args)))
    worker.start()
    printed = []
    assert wait_until(lambda: printed.append(capsys.readouterr().out) or
                      "waiting for a browser" in "".join(printed), 30), printed
    assert f"viewer: http://127.0.0.1:{port}/static/" in "".join(printed)
    assert "deflection drawn x20" in "".join(printed)
    rgb = screenshot(f"http://127.0.0.1:{port}/static/", 1500, tmp_path / "a.png")
    worker.join(20)
    assert not worker.is_alive(), "the viewer kept serving after the browser got the scene"
    assert link_pixels(rgb).sum() > 300
    assert record["viewer_url"] == f"http://127.0.0.1:{port}/static/"
    assert port not in _ports_listening()


def _ports_listening() -> set[int]:
    ports = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            next(f)
            ports |= {int(c[1].split(":")[1], 16) for c in (line.split() for line in f) if c[3] == "0A"}
    return ports


# -- sockets and process life cycle ----------------------------------------------------------
def test_every_listening_socket_is_loopback():
    with start_viewer() as viewer:
        sockets = listening_sockets(viewer.pid)
        assert len(sockets) >= 2, sockets      # the page/WebSocket port and the ZeroMQ port
        assert all(ipaddress.ip_address(a).is_loopback for a, _ in sockets), sockets
        assert (viewer.host, viewer.port) in sockets
        assert viewer.url == f"http://127.0.0.1:{viewer.port}/static/"


def test_host_opens_the_page_only():
    with start_viewer(host="0.0.0.0") as viewer:
        sockets = dict((p, a) for a, p in listening_sockets(viewer.pid))
        assert sockets.pop(viewer.port) == "0.0.0.0"
        assert sockets and all(ipaddress.ip_address(a).is_loopback for a in sockets.values())


def test_close_stops_the_server_and_frees_the_port():
    viewer = start_viewer()
    pid, port = viewer.pid, viewer.port
    viewer.close()
    assert process_gone(pid)
    with socket.socket() as s:
        s.bind(("127.0.0.1", port))
    viewer.close()                              # idempotent


def test_server_exits_when_its_parent_is_killed():
    code = ("from umsctl.viz.server import start_viewer\n"
            "v = start_viewer()\nprint(v.pid, flush=True)\nimport time\ntime.sleep(60)\n")
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        pid = int(parent.stdout.readline())
        assert not process_gone(pid)
        parent.send_signal(signal.SIGKILL)
        parent.wait()
        assert wait_until(lambda: process_gone(pid), 5), "orphaned viewer server still running"
    finally:
        parent.kill()
        parent.stdout.close()


# -- bad input -------------------------------------------------------------------------------
def test_explicit_port_in_use_is_a_clear_error():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(ViewerError, match=rf"port {port} on 127.0.0.1 is in use"):
            start_viewer(port=port)


def test_default_port_in_use_picks_the_next_and_says_so(monkeypatch, capsys):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        monkeypatch.setattr(server, "DEFAULT_PORT", port)
        with start_viewer() as viewer:
            assert viewer.port > port
            assert f"port {port}" in viewer.notice and str(viewer.port) in viewer.notice
    assert f"port {port}" in capsys.readouterr().err


def test_bad_host_and_port_are_clear_errors():
    with pytest.raises(ViewerError, match="cannot listen on 192.0.2.1"):
        start_viewer(host="192.0.2.1")          # TEST-NET-1: not an address of this machine
    with pytest.raises(ViewerError, match="out of range"):
        start_viewer(port=70000)


def test_missing_meshes_still_show_the_model(tmp_path, double_pendulum_urdf):
    urdf = tmp_path / "dp.urdf"
    urdf.write_text(double_pendulum_urdf.read_text().replace("meshes/link", "meshes/gone_link"))
    plant = load_plant_for_view(str(urdf))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ViewerWarning)
        info = write_html(tmp_path / "dp.html", plant, [("dp", [0.0], np.array([0.5, -1.0]))])
    missing = sorted(str(w.message).split("'")[1] for w in caught if w.category is ViewerWarning)
    assert [m.rsplit("/", 1)[1] for m in missing] == ["gone_link1.stl", "gone_link2.stl"]
    assert info.n_frames == 1 and info.deflection_scale is None
    page = (tmp_path / "dp.html").read_text()
    assert "umsctl: dp" in page
    objects = {c["path"].rsplit("/", 1)[1]: c["object"]["geometries"][0]["type"]
               for c in scene_commands(page) if c["type"] == "set_object" and "/visuals/" in c["path"]}
    assert objects["link1_0"] == objects["link2_0"] == "BoxGeometry"      # the stand-ins
    assert objects["base_link_0"] == "_meshfile"                            # the mesh that exists


def test_frame_count_is_bounded_before_allocating(plant, tmp_path):
    from umsctl.exceptions import ParameterError

    with pytest.raises(ParameterError, match="asks for 4e\\+12 frames, more than the limit of 100,000"):
        write_html(tmp_path / "a.html", plant, synthetic_runs(plant), fps=1e12)   # 4 s of runs
    assert not list(tmp_path.iterdir())


def test_html_into_a_missing_folder_is_a_clear_error(plant, tmp_path):
    with pytest.raises(ViewerError, match="does not exist"):
        write_html(tmp_path / "no" / "such.html", plant, synthetic_runs(plant))


# -- command-line entry points ---------------------------------------------------------------
def test_view_command_html_and_json(plant, tmp_path, capsys):
    from umsctl.viz.cli import add_view_arguments, view_command

    parser = argparse.ArgumentParser()
    add_view_arguments(parser)
    parser.add_argument("--json", action="store_true")
    out = tmp_path / "view.html"
    args = parser.parse_args(["--html", str(out), "--json", "--deflection-scale", "100"])
    assert view_command(plant, np.array([0.2, 0.3, 1e-3, 0.0]), args) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out) == {"html": str(out), "deflection_scale": 100.0}
    assert "deflection drawn x100" in captured.err and out.is_file()


def test_playback_command_does_nothing_without_its_options(plant):
    parser = argparse.ArgumentParser()
    add_playback_arguments(parser)
    assert playback_command(plant, synthetic_runs(plant), parser.parse_args([])) == {}


def test_keep_open_serves_until_ctrl_c():
    # Under nohup or as a background job SIGINT is ignored and would never interrupt: install
    # Python's own handler (KeyboardInterrupt) for this test.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        _serve_until_ctrl_c()
    finally:
        signal.signal(signal.SIGINT, previous)


def _serve_until_ctrl_c() -> None:
    with start_viewer() as viewer:
        started = time.monotonic()
        timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
        timer.start()
        viewer.wait_until_interrupted()      # returns on Ctrl-C (SIGINT), not before
        timer.join()
        assert time.monotonic() - started >= 0.3
        assert viewer.alive
