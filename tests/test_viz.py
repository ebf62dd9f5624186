"""Meshcat: the self-contained HTML export, the server mode, and a headless-browser look."""

import os
import shutil
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import scara_pin as sp
from scara_pin.cli import main
from scara_pin.viz.scene import html_commands


@pytest.fixture(scope="module")
def html_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("viz") / "both.html"
    assert main(["view", "--robot", "both", "--trajectory", "circle-2", "--controller",
                 "apd-smc", "--html", str(path)]) == 0
    return path


def test_html_holds_the_geometry_and_the_animation(html_file):
    html = html_file.read_text()
    assert html.lstrip().startswith("<!DOCTYPE html>") and "MeshCat.Viewer" in html
    assert "src=\"http" not in html  # nothing loaded from elsewhere
    cmds = html_commands(html)
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    for robot in ("rprr", "rrpr"):
        for part in ("base_link_0", "arm_0", "slider_0", "forearm_0", "tool_0"):
            assert f"/meshcat/{robot}/{part}" in objects
        assert f"/meshcat/paths/{robot}/reference" in objects
        assert f"/meshcat/paths/{robot}/actual" in objects
    anim = next(c for c in cmds if c["type"] == "set_animation")
    tracks = anim["animations"]
    assert len(tracks) == 14  # (5 bodies + 2 yaw pointers) x 2 robots
    keys = tracks[0]["clip"]["tracks"][0]["keys"]
    assert len(keys) == 61  # 2 s at 30 frames per second
    # the forearm moves: its position differs between the first and the middle frame
    fore = next(t for t in tracks if t["path"].endswith("rprr/forearm_0"))
    pos = fore["clip"]["tracks"][0]["keys"]
    assert np.linalg.norm(np.subtract(pos[0]["value"], pos[30]["value"])) > 1e-2


def test_existing_html_is_not_overwritten(html_file, capsys):
    assert main(["view", "--robot", "rprr", "--trajectory", "linear-1", "--controller", "pd",
                 "--html", str(html_file)]) == 2
    assert "--force" in capsys.readouterr().err


def test_view_replays_a_saved_run(tmp_path):
    run = tmp_path / "run.npz"
    assert main(["simulate", "--robot", "rrpr", "--trajectory", "linear-2", "--controller", "pd",
                 "--save", str(run), "--quiet"]) == 0
    out = tmp_path / "run.html"
    assert main(["view", "--robot", "rrpr", "--run", str(run), "--html", str(out)]) == 0
    objects = {c["path"] for c in html_commands(out.read_text()) if c["type"] == "set_object"}
    assert "/meshcat/rrpr/arm_0" in objects and "/meshcat/rprr/arm_0" not in objects
    assert main(["view", "--robot", "rprr", "--run", str(run), "--html",
                 str(tmp_path / "x.html")]) == 2


def test_server_mode_answers_on_localhost_and_cleans_up():
    exe = [sys.executable, "-m", "scara_pin.cli", "view", "--robot", "rprr", "--trajectory",
           "linear-1", "--controller", "pd"]
    proc = subprocess.Popen(exe, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 90
        line = ""
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if "http://" in line or proc.poll() is not None:
                break
        assert "http://127.0.0.1" in line, proc.stderr.read() if proc.poll() else line
        url = line.split()[2]
        with urllib.request.urlopen(url, timeout=10) as resp:
            assert resp.status == 200
            assert b"MeshCat" in resp.read()
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            raise
    assert proc.returncode == 143  # SIGTERM: stopped cleanly, 128 + 15
    time.sleep(0.5)
    with pytest.raises(OSError):  # the meshcat server is gone with it
        urllib.request.urlopen(url, timeout=2)


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium)")
def test_headless_chromium_shows_the_robot(html_file, tmp_path):
    from PIL import Image

    shot = tmp_path / "shot.png"
    subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                    "--no-first-run", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync",
                    f"--user-data-dir={tmp_path / 'profile'}", "--enable-unsafe-swiftshader",
                    "--use-angle=swiftshader", "--window-size=900,600",
                    "--virtual-time-budget=8000", f"--screenshot={shot}",
                    Path(html_file).as_uri()], capture_output=True, timeout=120, check=False)
    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    # the arm is orange (0.95, 0.55, 0.10) and the forearm yellow: look for such pixels
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    orange = (r > 180) & (g > 80) & (g < 200) & (b < 90)
    assert orange.sum() > 50, "no robot-coloured pixels in the screenshot"


def test_the_tool_s_yaw_and_its_reference_are_shown(html_file):
    """Two pointers on each tool: rotations about z by the run's yaw and its reference's,
    at the tool's position; at the last frame the reference pointer's angle is the
    reference yaw, q1 + q3 + q4 of the reference (rprr), computed here."""
    cmds = html_commands(html_file.read_text())
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    assert {"/meshcat/yaw/rprr/actual", "/meshcat/yaw/rprr/reference"} <= objects
    tracks = next(c for c in cmds if c["type"] == "set_animation")["animations"]
    ref = next(t for t in tracks if t["path"].endswith("yaw/rprr/reference"))
    quat = next(k for k in ref["clip"]["tracks"] if k["name"].endswith(".quaternion"))
    x, y, z, w = quat["keys"][-1]["value"]
    run = sp.simulate("rprr", "circle-2", "apd-smc")
    yaw_ref = run.q_ref[-1, [0, 2, 3]].sum()
    assert abs(x) < 1e-7 and abs(y) < 1e-7
    angle = 2 * np.arctan2(z, w)
    assert np.cos(angle - yaw_ref) == pytest.approx(1.0, abs=1e-6)


def test_animation_loops_and_the_scene_is_labelled(html_file):
    cmds = html_commands(html_file.read_text())
    anim = next(c for c in cmds if c["type"] == "set_animation")
    assert anim["options"]["repetitions"] == float("inf")
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    for robot in ("rprr", "rrpr"):
        assert f"/meshcat/labels/{robot}" in objects
        assert f"/meshcat/paths/{robot}/reference" in objects  # dots: stays blue


def test_the_camera_sees_both_robots_alike_and_the_floor_is_under_them(html_file):
    """The camera stands level with the middle of the row of robots, so both are as far
    from it; a floor grid at z = 0 spans both robots' bases, and meshcat's own grid is
    hidden."""
    cmds = html_commands(html_file.read_text())
    cam = [c for c in cmds if c["type"] == "set_property"
           and c["path"].startswith("/Cameras/default/rotated")][-1]["value"]
    world = np.array([cam[0], -cam[2], cam[1]])  # meshcat's camera frame is y-up
    bases = [np.array(next(c for c in cmds if c["type"] == "set_transform"
                           and c["path"] == f"/meshcat/labels/{r}")["matrix"]).reshape(4, 4).T
             [:3, 3] - [0, 0, 0.62] for r in ("rprr", "rrpr")]
    assert abs(bases[0][1] - bases[1][1]) > 0.3  # side by side along y
    d = [np.linalg.norm(world - b) for b in bases]
    assert abs(d[0] - d[1]) < 1e-6 and world[2] > 0.5 and world[0] > 1.0
    floor = next(c for c in cmds if c["type"] == "set_object"
                 and c["path"] == "/meshcat/floor")["object"]
    pts = np.frombuffer(floor["geometries"][0]["data"]["attributes"]["position"]["array"].data,
                        dtype=np.float32).reshape(-1, 3)
    assert np.all(pts[:, 2] == 0)
    lo, hi = min(b[1] for b in bases), max(b[1] for b in bases)
    assert pts[:, 1].min() < lo - 0.3 and pts[:, 1].max() > hi + 0.3
    assert any(c["type"] == "set_property" and c["path"] == "/Grid"
               and c["property"] == "visible" and c["value"] is False for c in cmds)


def test_cylinders_stand_along_their_joint_axis(html_file):
    """coal cylinders lie along z, meshcat's along y: each cylinder object carries a
    rotation that maps y onto the z axis (either sense: a cylinder is symmetric)."""
    cmds = html_commands(html_file.read_text())
    cylinders = [c for c in cmds if c["type"] == "set_object"
                 and c["object"]["geometries"][0]["type"] == "CylinderGeometry"]
    assert cylinders
    for c in cylinders:
        m = np.array(c["object"]["object"]["matrix"]).reshape(4, 4).T  # column-major
        np.testing.assert_allclose(np.abs(m[:3, :3] @ [0, 1, 0]), [0, 0, 1], atol=1e-12)


def _ws_status(port: int, host_header: str, origin: str | None, *,
               same_origin: bool = False) -> int:
    """Open a real websocket to the viewer on 127.0.0.1:port with the given headers;
    101 if it was accepted, else the HTTP status the server refused it with."""
    import asyncio

    from tornado.httpclient import HTTPClientError, HTTPRequest
    from tornado.websocket import websocket_connect

    headers = {"Host": host_header}
    if origin is not None:
        headers["Origin"] = origin
    if same_origin:  # what a browser sends from the rebinding page itself
        headers["Sec-Fetch-Site"] = "same-origin"

    async def connect() -> int:
        request = HTTPRequest(f"ws://127.0.0.1:{port}/", headers=headers, request_timeout=10)
        try:
            ws = await websocket_connect(request)
        except HTTPClientError as exc:
            return exc.code
        ws.close()
        return 101

    return asyncio.run(connect())


def test_viewer_refuses_dns_rebinding_and_other_schemes():
    from urllib.parse import urlparse

    from scara_pin.viz.scene import _stop_process, start_viewer

    vis = start_viewer()
    try:
        port = urlparse(vis.window.web_url).port
        local = f"127.0.0.1:{port}"
        assert _ws_status(port, local, f"http://{local}") == 101
        assert _ws_status(port, local, f"http://localhost:{port}") == 101
        assert _ws_status(port, f"localhost:{port}", None) == 101  # no Origin: not a browser
        # a DNS-rebinding page: its Host and Origin agree, and name another host
        evil = f"evil.example:{port}"
        assert _ws_status(port, evil, f"http://{evil}") == 403
        assert _ws_status(port, evil, None) == 403
        assert _ws_status(port, local, f"https://{local}") == 403  # another scheme
        assert _ws_status(port, local, f"http://127.0.0.1:{port + 1}") == 403  # another port
        assert _ws_status(port, local, "null") == 403
        assert _ws_status(port, evil, f"http://{evil}", same_origin=True) == 403
    finally:
        _stop_process(vis.window.server_proc)


def test_a_named_host_allows_that_host_only():
    from scara_pin.viz.server import allowed_netlocs, origin_allowed

    named = allowed_netlocs("192.0.2.5", 7000)
    assert named == {"192.0.2.5:7000"}
    assert origin_allowed("http://192.0.2.5:7000", "192.0.2.5:7000", named)
    assert not origin_allowed("http://127.0.0.1:7000", "192.0.2.5:7000", named)
    assert allowed_netlocs("::1", 7000) == allowed_netlocs("0.0.0.0", 7000) == {
        "127.0.0.1:7000", "localhost:7000", "[::1]:7000"}
    assert allowed_netlocs("::", 80) >= {"[::1]:80"}


def test_a_reused_viewer_writes_the_same_file_as_a_fresh_one(tmp_path):
    """write_html(..., vis=) clears the server's scene first: the second file holds its own
    scene and nothing of the first (the report writes four files on one server)."""
    from scara_pin.viz.scene import ViewItem, viewer, write_html
    robot = sp.load_robot("rprr")
    first = sp.simulate(robot="rprr", trajectory="linear-1", controller="pd")
    second = sp.simulate(robot="rprr", trajectory="circle-1", controller="pd")
    with viewer() as vis:
        write_html(tmp_path / "a.html", [ViewItem(robot, first)], vis=vis)
        reused = write_html(tmp_path / "b.html", [ViewItem(robot, second)], vis=vis)
    fresh = write_html(tmp_path / "c.html", [ViewItem(robot, second)])

    def scene(path):  # what each command does where (geometry UUIDs are random)
        cmds = html_commands(path.read_text())
        return ([(c["type"], c["path"]) for c in cmds],
                next(c for c in cmds if c["type"] == "set_animation")["animations"])
    assert scene(reused) == scene(fresh)
    assert scene(reused)[1] != scene(tmp_path / "a.html")[1]


def test_an_idle_connection_to_the_viewer_is_closed():
    """A client that connects to the viewer's web server and sends nothing is dropped
    after the idle time (IDLE_CONNECTION_S by default; 2 s here), not kept open."""
    import socket
    import subprocess
    import sys
    import time
    from urllib.parse import urlparse

    idle = 2.0
    server = subprocess.Popen([sys.executable, "-m", "scara_pin.viz.server", "--host",
                               "127.0.0.1", "--idle-seconds", str(idle)],
                              stdout=subprocess.PIPE, text=True)
    try:
        url = next(line.split("=", 1)[1].strip() for line in server.stdout
                   if line.startswith("web_url="))
        port = urlparse(url).port
        with socket.create_connection(("127.0.0.1", port), timeout=60) as s:
            t0 = time.monotonic()
            assert s.recv(1) == b""  # the server closed it
            waited = time.monotonic() - t0
        assert idle - 1 <= waited <= idle + 10, waited
    finally:
        server.kill()
        server.wait()


def test_the_still_draws_each_arm_to_its_tool_and_names_every_line(rprr, rrpr):
    """The chain's last point is the tool by the closed-form FK (independent of
    Pinocchio); the legend names the two paths and each instant."""
    from matplotlib.figure import Figure

    from scara_pin.model.kinematics import analytic_fk
    from scara_pin.viz.scene import ViewItem
    from scara_pin.viz.still import INSTANTS, chain_points, draw_still

    q = np.array([0.4, 0.12, -0.9, 0.3])
    for robot in (rprr, rrpr):
        qr = q if robot.name == "rprr" else q[[0, 2, 1, 3]]
        pts = chain_points(robot, qr)
        assert pts.shape == (robot.nv + 2, 3)
        np.testing.assert_allclose(pts[-1], analytic_fk(robot, qr)[:3], atol=1e-12)
    runs = [sp.simulate(r.name, "linear-1", "pd", t_end=0.2) for r in (rprr, rrpr)]
    items = [ViewItem(r, run, (0.0, y, 0.0)) for r, run, y in
             zip((rprr, rrpr), runs, (-0.6, 0.6), strict=True)]
    fig = Figure()
    draw_still(fig, items, title="linear-1")
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels[:2] == ["reference path", "actual tool path"]
    assert len(labels) == 2 + len(INSTANTS)
