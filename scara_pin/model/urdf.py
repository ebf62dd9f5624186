"""URDF generation for both SCARA topologies from one parameter set (lxml; yourdfpy reads
the result back in the tests, an independent parser, and in :func:`build_urdf`).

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
import io
from pathlib import Path

import numpy as np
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


def _numbers(values) -> str:
    """A URDF attribute of numbers: each as Python prints a float, space-separated."""
    return " ".join(str(float(v)) for v in np.atleast_1d(values))


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw [rad] of a rotation matrix (fixed axes x, y, z: URDF's rpy)."""
    return (float(np.arctan2(R[2, 1], R[2, 2])),
            float(np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))),
            float(np.arctan2(R[1, 0], R[0, 0])))


def _origin(parent: etree._Element, x=0.0, y=0.0, z=0.0, R=None) -> None:
    etree.SubElement(parent, "origin", xyz=_numbers((x, y, z)),
                     rpy=_numbers(_rpy(np.eye(3) if R is None else R)))


def _visual(link: etree._Element, name: str, colour: str, origin: dict, geometry: str,
            **size) -> None:
    visual = etree.SubElement(link, "visual", name=name)
    etree.SubElement(etree.SubElement(visual, "geometry"), geometry,
                     **{k: _numbers(v) for k, v in size.items()})
    _origin(visual, **origin)
    material = etree.SubElement(visual, "material", name=f"{colour}_color")
    etree.SubElement(material, "color", rgba=_numbers(_COLORS[colour]))


def _inertial(link: etree._Element, mass: float, inertia: np.ndarray, com=(0.0, 0.0, 0.0)
              ) -> None:
    check_inertia(inertia)
    inertial = etree.SubElement(link, "inertial")
    _origin(inertial, *com)
    etree.SubElement(inertial, "mass", value=_numbers(mass))
    etree.SubElement(inertial, "inertia", **{
        f"i{a}{b}": _numbers(inertia[i, j]) for i, j, a, b in
        ((0, 0, "x", "x"), (0, 1, "x", "y"), (0, 2, "x", "z"), (1, 1, "y", "y"),
         (1, 2, "y", "z"), (2, 2, "z", "z"))})


def _box_link(robot: etree._Element, part: Part, height: float) -> None:
    """A horizontal link along +x from its proximal axis (arm, forearm)."""
    link = etree.SubElement(robot, "link", name=part.name)
    _inertial(link, part.mass, inertia_tensor(part, height), (part.com, 0.0, 0.0))
    _visual(link, f"{part.name}_visual", part.name, {"x": part.length / 2.0}, "box",
            size=(part.length, 0.05, height))


def _axis_link(robot: etree._Element, part: Part, radius: float, *,
               extra_mass: float = 0.0) -> None:
    """A vertical part centred on its joint axis (slider, tool); the COM is on the axis."""
    lumped = Part(part.name, part.mass + extra_mass, part.length, part.com, part.izz)
    link = etree.SubElement(robot, "link", name=part.name)
    _inertial(link, lumped.mass, inertia_tensor(lumped, part.length))
    _visual(link, f"{part.name}_visual", part.name,
            {"z": -part.length / 2.0 if part.name == "tool" else 0.0}, "cylinder",
            radius=radius, length=part.length)


def _joint(robot: etree._Element, name: str, kind: str, parent: str, child: str,
           **origin) -> None:
    joint = etree.SubElement(robot, "joint", name=name, type=kind)
    etree.SubElement(joint, "parent", link=parent)
    etree.SubElement(joint, "child", link=child)
    _origin(joint, **origin)
    if kind == "fixed":
        return
    etree.SubElement(joint, "axis", xyz=_numbers((0.0, 0.0, 1.0)))
    lim = _PRISMATIC_LIMIT if kind == "prismatic" else _REVOLUTE_LIMIT
    etree.SubElement(joint, "limit", effort=_numbers(1000.0), velocity=_numbers(20.0),
                     lower=_numbers(-lim), upper=_numbers(lim))


def urdf_tree(topology: str, params: RobotParams | None = None) -> etree._Element:
    """The URDF of ``topology`` ("rprr" or "rrpr") for ``params`` (default the thesis
    preset), as an lxml element.

    The payload, if any, is lumped into the tool (a point mass on its axis).
    """
    if topology not in ROBOT_NAMES:
        raise ScaraPinError(f"unknown robot {topology!r}: expected one of {', '.join(ROBOT_NAMES)}")
    p = params or get_preset("thesis")
    robot = etree.Element("robot", name=f"scara_{topology}")
    base = etree.SubElement(robot, "link", name="base_link")
    _visual(base, "base_visual", "base", {"z": p.d0 / 2.0}, "cylinder", radius=0.05,
            length=p.d0)
    _box_link(robot, p.arm, LINK_HEIGHT)
    _axis_link(robot, p.slider, 0.025)
    _box_link(robot, p.forearm, LINK_HEIGHT)
    _axis_link(robot, p.tool, 0.015, extra_mass=p.payload)
    etree.SubElement(robot, "link", name="ee")
    _joint(robot, "joint1", "revolute", "base_link", "arm", z=p.d0)
    if topology == "rprr":
        _joint(robot, "joint2", "prismatic", "arm", "slider", x=p.L1)
        _joint(robot, "joint3", "revolute", "slider", "forearm")
        _joint(robot, "joint4", "revolute", "forearm", "tool", x=p.L3)
    else:
        _joint(robot, "joint2", "revolute", "arm", "forearm", x=p.L1)
        _joint(robot, "joint3", "prismatic", "forearm", "slider", x=p.L3)
        _joint(robot, "joint4", "revolute", "slider", "tool")
    _joint(robot, "ee_joint", "fixed", "tool", "ee")
    return robot


def build_urdf(topology: str, params: RobotParams | None = None):
    """The URDF of :func:`urdf_tree` as a ``yourdfpy.URDF`` (its scene graph, forward
    kinematics and meshes; yourdfpy is imported here, not at start)."""
    import yourdfpy

    return yourdfpy.URDF.load(io.BytesIO(urdf_string(topology, params).encode()),
                              build_scene_graph=True, load_meshes=False)


def urdf_string(topology: str, params: RobotParams | None = None) -> str:
    """The URDF XML text of ``topology`` for ``params`` (pretty-printed, with a header)."""
    return _urdf_string(topology, params or get_preset("thesis"))


@functools.lru_cache(maxsize=256)
def _urdf_string(topology: str, p: RobotParams) -> str:
    """urdf_string, cached by value (RobotParams is frozen): sweeps load many robots."""
    root = urdf_tree(topology, p)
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
