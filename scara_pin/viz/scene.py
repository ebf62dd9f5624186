"""Meshcat viewing: an interactive server and self-contained HTML animations.

The robots' visual geometry (boxes and cylinders of the generated URDF) is read
with Pinocchio (``buildGeomFromUrdfString``) and posed by
``updateGeometryPlacements``; the reference path is drawn as a blue line with dots
(visible where the red line of the actual path covers it), each robot is labelled
with its name and controller, and the animation loops. ``write_html`` starts a local
meshcat server, records the scene and its animation, asks the server for the
standalone page (three.js inlined), writes it atomically and stops the server: the
file opens in a browser with no server running. meshcat is imported here only.
"""

from __future__ import annotations

import base64
import contextlib
import io
import os
import re
import subprocess
import sys
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import umsgpack
from meshcat.animation import Animation
from meshcat.commands import Delete
from meshcat.path import Path as MeshcatPath
from pinocchio.visualize.meshcat_visualizer import loadPrimitive

from ..core.errors import ScaraPinError
from ..core.io import check_file_target, text_writer, write_file
from ..core.validation import number, positive
from ..model.robot import Robot, load_robot
from ..sim.result import SimulationResult

#: Colours of the reference path and the actual tool path (RGB hex).
REFERENCE_COLOR = 0x1F77B4
ACTUAL_COLOR = 0xD62728


@dataclass(frozen=True)
class ViewItem:
    """One robot in the scene: its model, a run to replay, and where to place it."""

    robot: Robot
    result: SimulationResult
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def prefix(self) -> str:
        return self.robot.name



def visual_model(robot: Robot) -> pin.GeometryModel:
    """The robot's visual GeometryModel, from its URDF text."""
    if not robot.urdf_xml:
        raise ScaraPinError(f"robot {robot.name!r} has no URDF text to take geometry from")
    return pin.buildGeomFromUrdfString(robot.model, robot.urdf_xml, pin.GeometryType.VISUAL)


def _shape(geometry_object):
    """The meshcat geometry of a visual primitive, by Pinocchio's own ``loadPrimitive``
    (which also turns coal's z-axis cylinders into meshcat's y-axis ones)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        shape = loadPrimitive(geometry_object)
    if shape is None:
        kind = type(geometry_object.geometry).__name__
        raise ScaraPinError(f"visual geometry {kind} of {geometry_object.name!r} is not "
                            "supported (boxes, cylinders, spheres, capsules, cones)")
    return shape


class _Posed:
    """A robot's geometry in a meshcat scene, posable by q."""

    def __init__(self, vis, item: ViewItem) -> None:
        self.item = item
        self.model = item.robot.model
        self.data = self.model.createData()
        self.geom = visual_model(item.robot)
        self.gdata = pin.GeometryData(self.geom)
        self.offset = np.eye(4)
        self.offset[:3, 3] = item.offset
        self.names = []
        for go in self.geom.geometryObjects:
            shape = _shape(go)
            color = go.meshColor
            rgb = int(255 * color[0]) << 16 | int(255 * color[1]) << 8 | int(255 * color[2])
            name = f"{item.prefix}/{go.name}"
            vis[name].set_object(shape, mg.MeshLambertMaterial(color=rgb, opacity=float(color[3])))
            self.names.append(name)

    def transforms(self, q: np.ndarray) -> list[np.ndarray]:
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata)
        return [self.offset @ m.homogeneous for m in self.gdata.oMg]

    def pose(self, target, q: np.ndarray) -> None:
        for name, T in zip(self.names, self.transforms(q), strict=True):
            target[name].set_transform(T)


def _line(vis, name: str, points: np.ndarray, color: int, offset) -> None:
    pts = (np.asarray(points) + np.asarray(offset)).T.astype(np.float32)
    vis[name].set_object(mg.Line(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=color)))


def _dots(vis, name: str, points: np.ndarray, color: int, offset, *, every: int = 10,
          size: float = 0.005) -> None:
    """The reference path as dots (every ``every``-th sample): a dotted line that stays
    blue where the actual path's red line runs over it (two lines there look black)."""
    pts = (np.asarray(points)[::every] + np.asarray(offset)).T.astype(np.float32)
    vis[name].set_object(mg.Points(mg.PointsGeometry(pts),
                                   mg.PointsMaterial(size=size, color=color)))


def _label(vis, name: str, text: str, position) -> None:
    """A text label floating in the scene: meshcat's canvas text texture on a plane that
    faces the default camera (front side only, so it never shows mirrored)."""

    class Plane(mg.Geometry):
        def lower(self, object_data):
            return {"uuid": self.uuid, "type": "PlaneGeometry", "width": 0.3, "height": 0.3}

    texture = mg.GenericTexture({"type": "_text", "text": text, "font_size": 48,
                                 "font_face": "sans-serif"})
    vis[name].set_object(mg.Mesh(Plane(), mg.MeshBasicMaterial(map=texture, transparent=True,
                                                              side=0)))
    # normal +z -> -y (rotate +90 deg about x), then toward the camera on +x (90 deg about
    # z: the text's x axis is then +y, the camera's right)
    a, b = np.pi / 2, np.pi / 2
    Rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    Rz = np.array([[np.cos(b), -np.sin(b), 0], [np.sin(b), np.cos(b), 0], [0, 0, 1]])
    T = np.eye(4)
    T[:3, :3] = Rz @ Rx
    T[:3, 3] = position
    vis[name].set_transform(T)


#: Most animation frames a scene holds (10 minutes at 30 frames/s), and most points of
#: a drawn path: a longer run is shown at a lower frame rate, its paths thinned.
MAX_FRAMES = 18_000
#: The highest frame rate an animation takes [1/s].
MAX_FPS = 240.0
MAX_PATH_POINTS = 20_000


def animation_rate(duration: float, fps: float = 30.0) -> float:
    """The frame rate [1/s] a run of ``duration`` [s] is animated at: ``fps``, or less,
    so that the animation holds at most :data:`MAX_FRAMES` frames (still real time)."""
    return min(fps, (MAX_FRAMES - 1) / duration) if duration > 0 else fps


#: Length of the pointers that show the tool's yaw and its reference [m].
YAW_POINTER_M = 0.08


def _yaw_pointers(vis, prefix: str) -> None:
    """Two flat bars on the tool axis, pointing along the tool's yaw (actual) and its
    reference's: their angle is the yaw error (the position error alone hides it)."""
    for which, color, opacity in (("actual", ACTUAL_COLOR, 1.0),
                                  ("reference", REFERENCE_COLOR, 0.6)):
        vis[f"yaw/{prefix}/{which}"].set_object(
            mg.Box([YAW_POINTER_M, 0.012, 0.004]),
            mg.MeshLambertMaterial(color=color, opacity=opacity, transparent=opacity < 1))


def yaw_pointer(p, yaw: float, offset) -> np.ndarray:
    """The pose (4 x 4) of a yaw pointer at tool position ``p`` [m]: rotated by ``yaw``
    about z, reaching from the tool axis outward."""
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = np.asarray(p) + np.asarray(offset) + T[:3, :3] @ [YAW_POINTER_M / 2, 0.0, 0.0]
    return T


def _thinned(points: np.ndarray) -> np.ndarray:
    step = max(1, -(-len(points) // MAX_PATH_POINTS))
    return points if step == 1 else np.vstack([points[::step], points[-1:]])


def build_scene(vis, items: Sequence[ViewItem], *, fps: float = 30.0):
    """Put the robots and their paths into ``vis`` and attach an animation at ``fps``
    (real time; fewer frames per second for a run so long that it would need more than
    :data:`MAX_FRAMES`, :func:`animation_rate`). Returns the number of animation
    frames."""
    if not items:
        raise ScaraPinError("nothing to show: give at least one robot and run")
    positive(fps, "fps (animation frames per second)", high=MAX_FPS)
    posed = []
    for item in items:
        p = _Posed(vis, item)
        p.pose(vis, item.result.q[0])
        p_ref, p_act = _thinned(item.result.p_ref), _thinned(item.result.p)
        _dots(vis, f"paths/{item.prefix}/reference", p_ref, REFERENCE_COLOR, item.offset)
        _line(vis, f"paths/{item.prefix}/actual", p_act, ACTUAL_COLOR, item.offset)
        info = item.result.info
        _label(vis, f"labels/{item.prefix}", f"{info.robot} {info.controller}",
               np.asarray(item.offset) + np.array([0.0, 0.0, 0.62]))
        _yaw_pointers(vis, item.prefix)
        posed.append(p)
    duration = max(float(i.result.t[-1]) for i in items)
    fps = animation_rate(duration, fps)
    n_frames = min(int(round(duration * fps)) + 1, MAX_FRAMES)
    anim = Animation(default_framerate=fps)
    for k in range(n_frames):
        t = k / fps
        with anim.at_frame(vis, k) as frame:
            for p in posed:
                r = p.item.result
                i = min(int(np.searchsorted(r.t, t)), len(r.t) - 1)
                p.pose(frame, r.q[i])
                for which, pos, yaw in (("actual", r.p[i], r.yaw[i]),
                                        ("reference", r.p_ref[i], r.yaw_ref[i])):
                    frame[f"yaw/{p.item.prefix}/{which}"].set_transform(
                        yaw_pointer(pos, yaw, p.item.offset))
    vis.set_animation(anim, play=True, repetitions=float("inf"))  # loops until paused
    _floor(vis, items)
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", camera_position([i.offset for i in items]).tolist())
    return n_frames


#: Spacing of the floor grid under the robots [m], and its margin around them [m].
FLOOR_STEP_M, FLOOR_MARGIN_M = 0.1, 0.6


def _floor(vis, items: Sequence[ViewItem]) -> None:
    """A grid at z = 0 under the robots (every :data:`FLOOR_STEP_M`), in place of
    meshcat's 20 m one, whose lines all sit far off toward the horizon at this scale."""
    offsets = np.array([i.offset for i in items], dtype=float)
    lo = offsets[:, :2].min(axis=0) - FLOOR_MARGIN_M
    hi = offsets[:, :2].max(axis=0) + FLOOR_MARGIN_M
    xs = np.arange(lo[0], hi[0] + 1e-9, FLOOR_STEP_M)
    ys = np.arange(lo[1], hi[1] + 1e-9, FLOOR_STEP_M)
    segments = [((x, lo[1], 0.0), (x, hi[1], 0.0)) for x in xs]
    segments += [((lo[0], y, 0.0), (hi[0], y, 0.0)) for y in ys]
    pts = np.array(segments, dtype=np.float32).reshape(-1, 3).T
    vis["floor"].set_object(mg.LineSegments(mg.PointsGeometry(pts),
                                            mg.LineBasicMaterial(color=0x9A9A9A)))
    vis["/Grid"].set_property("visible", False)


def camera_position(offsets) -> np.ndarray:
    """The default camera's position, in meshcat's y-up camera frame (world (x, y, z) is
    (x, -z, y) there): on the +x side, level with the middle of the robots' row, 1 m back
    plus 0.6 of the row's length (every robot about the same size) and 0.75 m up. The
    camera looks at the origin, the middle of the default two-robot row."""
    offsets = np.atleast_2d(np.asarray(offsets, dtype=float))
    mid_y = float(offsets[:, 1].mean())
    spread = float(np.ptp(offsets[:, 1])) if len(offsets) > 1 else 0.0
    x, y, z = 1.0 + 0.6 * spread, mid_y, 0.75  # world
    return np.array([x, z, -y])


def start_viewer(*, host: str = "127.0.0.1"):
    """A meshcat Visualizer with its own server (:mod:`scara_pin.viz.server`).

    The server's web port listens on ``host`` only (default: loopback), its ZeroMQ
    port on 127.0.0.1, and it exits with this process, even after SIGKILL.
    meshcat's own banner is swallowed (callers print the URL where they want it).
    """
    cmd = [sys.executable, "-u", "-m", "scara_pin.viz.server", "--host", host,
           "--parent", str(os.getpid())]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            stdin=subprocess.DEVNULL)
    urls = {}
    while len(urls) < 2:
        line = proc.stdout.readline().decode("utf-8", "replace").strip()
        if not line and proc.poll() is not None:
            raise ScaraPinError(f"the meshcat server did not start (exit status "
                                f"{proc.returncode}); is --host {host!r} an address of "
                                "this machine?")
        key, _, value = line.partition("=")
        if key in ("zmq_url", "web_url"):
            urls[key] = value
    proc.stdout.close()
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            vis = meshcat.Visualizer(zmq_url=urls["zmq_url"])
    except BaseException:
        _stop_process(proc)
        raise
    vis.window.server_proc = proc
    vis.window.web_url = urls["web_url"]
    return vis


def _stop_process(proc) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except Exception:  # noqa: BLE001 - last resort
            proc.kill()
            proc.wait()


def stop_viewer(vis) -> None:
    """Stop the meshcat server started by :func:`start_viewer`."""
    proc = getattr(vis.window, "server_proc", None)
    if proc is not None:
        _stop_process(proc)


def html_commands(html: str) -> list[dict]:
    """Decode the scene commands embedded in a meshcat static HTML page (for checks)."""
    blobs = re.findall(r'data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


@contextlib.contextmanager
def viewer(*, host: str = "127.0.0.1"):
    """A viewer of :func:`start_viewer` for a ``with`` block, stopped at its end."""
    vis = start_viewer(host=host)
    try:
        yield vis
    finally:
        stop_viewer(vis)


def write_html(path: str | Path, items: Sequence[ViewItem], *, fps: float = 30.0,
               overwrite: bool = False, vis=None) -> Path:
    """Write a self-contained HTML animation of ``items`` to ``path`` (whole or not at
    all; an existing file is replaced only with ``overwrite``). ``vis``: a running
    :func:`viewer` to reuse (its scene is cleared first; starting a server takes about
    1.5 s), else one is started for this file."""
    path = check_file_target(path, overwrite=overwrite, option="overwrite=True (CLI: --force)")
    with contextlib.ExitStack() as stack:
        if vis is None:
            vis = stack.enter_context(viewer())
        else:
            # the server's whole scene tree (cameras and animation too), not just /meshcat
            vis.window.send(Delete(MeshcatPath()))
        build_scene(vis, items, fps=fps)
        html = vis.static_html()
    return write_file(path, text_writer(html), overwrite=overwrite,
                      option="overwrite=True (CLI: --force)")


def render_static(results, *, spacing: float = 0.6, fps: float = 30.0):
    """The animation of one run or several, side by side along y, as meshcat's own
    notebook cell (``Visualizer.render_static``: an iframe holding the whole scene, so a
    notebook saved as HTML plays it without a server)."""
    number(spacing, "spacing [m]")
    positive(fps, "fps (animation frames per second)", high=MAX_FPS)
    runs = [results] if isinstance(results, SimulationResult) else list(results)
    if not runs or not all(isinstance(r, SimulationResult) for r in runs):
        raise ScaraPinError("show takes a SimulationResult or a list of them")
    items = [ViewItem(load_robot(r.info.robot_source or r.info.robot, gravity=r.info.gravity),
                      r, (0.0, spacing * (i - (len(runs) - 1) / 2), 0.0))
             for i, r in enumerate(runs)]
    with viewer() as vis:
        build_scene(vis, items, fps=fps)
        return vis.render_static()


def serve(items: Sequence[ViewItem], *, fps: float = 30.0, announce=print,
          stop_after: float | None = None, host: str = "127.0.0.1") -> None:
    """Show ``items`` on a meshcat server listening on ``host`` (default: loopback only)
    and keep serving until interrupted (or for ``stop_after`` seconds). ``announce``
    receives the viewer URL."""
    with viewer(host=host) as vis:
        build_scene(vis, items, fps=fps)
        announce(vis.url())
        t0 = time.monotonic()
        while stop_after is None or time.monotonic() - t0 < stop_after:
            time.sleep(0.2)
