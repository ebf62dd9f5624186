"""URDF generation for both SCARA topologies from one parameter set (yourdfpy).

``rprr`` (variant):  base -R(z)- arm -P(z)- slider -R(z)- forearm -R(z)- tool
``rrpr`` (standard): base -R(z)- arm -R(z)- forearm -P(z)- slider -R(z)- tool

All joint axes are +z; links lie along +x at q = 0. The first axis stands at
height ``d0``; the end-effector frame ``ee`` sits on the tool axis at height
``d0 + d`` (no tool offset), as in the thesis FK ``z = d + 0.25``.

Inertia tensors: only Izz enters these dynamics, and the published Izz are far
below a uniform bar's (4 kg x 0.25 m gives m L^2 / 12 = 0.021 kg m^2, published
0.002). Each part therefore carries the tensor of the *equivalent solid
cylinder* about its vertical axis, radius sqrt(2 Izz / m) and height of the part:
Ixx = Iyy = Izz / 2 + m h^2 / 12. That tensor is physically valid (it satisfies
the triangle inequalities MuJoCo checks), has the published Izz, and comes from a
real shape.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import yourdfpy
from lxml import etree

from ..core.errors import ScaraPinError
from .params import ROBOT_NAMES, Part, RobotParams, get_preset

#: Height of the arm and forearm (for the cylinder-equivalent Ixx, Iyy and the visuals) [m].
LINK_HEIGHT = 0.04
#: Repository folder of the committed URDF files.
URDF_DIR = Path(__file__).resolve().parents[2] / "urdf"

_COLORS = {
    "base": (0.35, 0.35, 0.38, 1.0),
    "arm": (0.95, 0.55, 0.10, 1.0),
    "slider": (0.20, 0.45, 0.85, 1.0),
    "forearm": (0.95, 0.75, 0.15, 1.0),
    "tool": (0.15, 0.70, 0.35, 1.0),
}
_REVOLUTE_LIMIT = 2.0 * np.pi
_PRISMATIC_LIMIT = 0.4


def inertia_tensor(part: Part, height: float) -> np.ndarray:
    """Inertia tensor about the COM of the equivalent solid cylinder [kg m^2].

    Izz is the part's; Ixx = Iyy = Izz / 2 + m h^2 / 12 (solid cylinder with
    m r^2 / 2 = Izz, height h).
    """
    ixx = part.izz / 2.0 + part.mass * height**2 / 12.0
    return np.diag([ixx, ixx, part.izz])


def check_inertia(inertia: np.ndarray) -> None:
    """Raise if a 3x3 inertia tensor is not symmetric positive definite or
    breaks the triangle inequality of its principal moments."""
    inertia = np.asarray(inertia, dtype=float)
    if inertia.shape != (3, 3) or not np.allclose(inertia, inertia.T):
        raise ScaraPinError("inertia tensor must be a symmetric 3x3 matrix")
    principal = np.linalg.eigvalsh(inertia)
    if principal[0] <= 0:
        raise ScaraPinError(f"inertia tensor is not positive definite: {principal}")
    a, b, c = principal
    if a + b < c * (1 - 1e-12):
        raise ScaraPinError(f"principal moments {principal} break the triangle inequality")


def _translation(x=0.0, y=0.0, z=0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _material(name: str) -> yourdfpy.Material:
    color = yourdfpy.Color(rgba=np.array(_COLORS[name]))
    return yourdfpy.Material(name=f"{name}_color", color=color)


def _box_link(part: Part, height: float) -> yourdfpy.Link:
    """A horizontal link along +x from its proximal axis (arm, forearm)."""
    inertia = inertia_tensor(part, height)
    check_inertia(inertia)
    visual = yourdfpy.Visual(
        name=f"{part.name}_visual",
        origin=_translation(part.length / 2.0),
        geometry=yourdfpy.Geometry(box=yourdfpy.Box(size=np.array([part.length, 0.05, height]))),
        material=_material(part.name),
    )
    return yourdfpy.Link(
        name=part.name,
        inertial=yourdfpy.Inertial(origin=_translation(part.com), mass=part.mass, inertia=inertia),
        visuals=[visual],
        collisions=[],
    )


def _axis_link(part: Part, radius: float, *, extra_mass: float = 0.0) -> yourdfpy.Link:
    """A vertical part centred on its joint axis (slider, tool); the COM is on the axis."""
    lumped = Part(part.name, part.mass + extra_mass, part.length, part.com, part.izz)
    inertia = inertia_tensor(lumped, part.length)
    check_inertia(inertia)
    visual = yourdfpy.Visual(
        name=f"{part.name}_visual",
        origin=_translation(z=-part.length / 2.0 if part.name == "tool" else 0.0),
        geometry=yourdfpy.Geometry(
            cylinder=yourdfpy.Cylinder(radius=radius, length=part.length)
        ),
        material=_material(part.name),
    )
    return yourdfpy.Link(
        name=part.name,
        inertial=yourdfpy.Inertial(origin=np.eye(4), mass=lumped.mass, inertia=inertia),
        visuals=[visual],
        collisions=[],
    )


def _joint(name, kind, parent, child, origin) -> yourdfpy.Joint:
    lim = _PRISMATIC_LIMIT if kind == "prismatic" else _REVOLUTE_LIMIT
    return yourdfpy.Joint(
        name=name,
        type=kind,
        parent=parent,
        child=child,
        origin=origin,
        axis=np.array([0.0, 0.0, 1.0]),
        limit=yourdfpy.Limit(effort=1000.0, velocity=20.0, lower=-lim, upper=lim),
    )


def build_urdf(topology: str, params: RobotParams | None = None) -> yourdfpy.URDF:
    """Build the URDF of ``topology`` ("rprr" or "rrpr") from ``params``.

    The payload, if any, is lumped into the tool (a point mass on its axis).
    """
    if topology not in ROBOT_NAMES:
        raise ScaraPinError(f"unknown robot {topology!r}: expected one of {', '.join(ROBOT_NAMES)}")
    p = params or get_preset("thesis")
    base = yourdfpy.Link(
        name="base_link",
        inertial=None,
        visuals=[
            yourdfpy.Visual(
                name="base_visual",
                origin=_translation(z=p.d0 / 2.0),
                geometry=yourdfpy.Geometry(cylinder=yourdfpy.Cylinder(radius=0.05, length=p.d0)),
                material=_material("base"),
            )
        ],
        collisions=[],
    )
    links = [
        base,
        _box_link(p.arm, LINK_HEIGHT),
        _axis_link(p.slider, 0.025),
        _box_link(p.forearm, LINK_HEIGHT),
        _axis_link(p.tool, 0.015, extra_mass=p.payload),
        yourdfpy.Link(name="ee", inertial=None, visuals=[], collisions=[]),
    ]
    if topology == "rprr":
        joints = [
            _joint("joint1", "revolute", "base_link", "arm", _translation(z=p.d0)),
            _joint("joint2", "prismatic", "arm", "slider", _translation(p.L1)),
            _joint("joint3", "revolute", "slider", "forearm", np.eye(4)),
            _joint("joint4", "revolute", "forearm", "tool", _translation(p.L3)),
        ]
    else:
        joints = [
            _joint("joint1", "revolute", "base_link", "arm", _translation(z=p.d0)),
            _joint("joint2", "revolute", "arm", "forearm", _translation(p.L1)),
            _joint("joint3", "prismatic", "forearm", "slider", _translation(p.L3)),
            _joint("joint4", "revolute", "slider", "tool", np.eye(4)),
        ]
    joints.append(yourdfpy.Joint(name="ee_joint", type="fixed", parent="tool", child="ee",
                                 origin=np.eye(4)))
    robot = yourdfpy.Robot(name=f"scara_{topology}", links=links, joints=joints,
                           materials=[], transmission=[], gazebo=[])
    return yourdfpy.URDF(robot=robot, build_scene_graph=False, load_meshes=False)


def urdf_string(topology: str, params: RobotParams | None = None) -> str:
    """The URDF XML text of ``topology`` for ``params`` (pretty-printed, with a header)."""
    return _urdf_string(topology, params or get_preset("thesis"))


@functools.lru_cache(maxsize=256)
def _urdf_string(topology: str, p: RobotParams) -> str:
    """urdf_string, cached by value (RobotParams is frozen): sweeps load many robots."""
    root = build_urdf(topology, p).write_xml().getroot()
    root.insert(0, etree.Comment(
        f" generated by scara_pin.model.urdf from preset {p.preset!r}"
        f" (payload {p.payload} kg, g {p.gravity} m/s^2 is not part of a URDF); do not edit "
    ))
    return etree.tostring(root, pretty_print=True, xml_declaration=True,
                          encoding="UTF-8").decode()


def write_urdfs(directory: Path | str = URDF_DIR, params: RobotParams | None = None) -> list[Path]:
    """Write ``scara_rprr.urdf`` and ``scara_rrpr.urdf`` into ``directory``."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for topology in ROBOT_NAMES:
        path = directory / f"scara_{topology}.urdf"
        path.write_text(urdf_string(topology, params))
        paths.append(path)
    return paths
