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

from scara_pin.cli import main
from scara_pin.viz import html_commands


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
    assert len(tracks) == 10  # 5 bodies x 2 robots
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


def test_animation_loops_and_the_scene_is_labelled(html_file):
    cmds = html_commands(html_file.read_text())
    anim = next(c for c in cmds if c["type"] == "set_animation")
    assert anim["options"]["repetitions"] == float("inf")
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    for robot in ("rprr", "rrpr"):
        assert f"/meshcat/labels/{robot}" in objects
        assert f"/meshcat/paths/{robot}/reference_dots" in objects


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
