"""Physical parameters of the four SCARA parts, the named presets, and errors.

One parameter source feeds both topologies. The same four
parts are connected as R-P-R-R (``rprr``, the variant) or R-R-P-R (``rrpr``, the
standard SCARA):

============  ========  ==========  =====================  =================
part          mass kg   length m    COM from prox. axis m  Izz about COM
============  ========  ==========  =====================  =================
arm           4         0.25        0.125 along the arm    0.002
slider        2         0.15        on the vertical axis   0.0002
forearm       4         0.25        0.125 along forearm    0.002
tool          2         0.15        on the tool axis       0.0002
============  ========  ==========  =====================  =================

These are the values of the thesis appendix code (``robot.mass = [0.2 0.1 0.2
0.1]*20``, ``robot.I = [01 0.1 01 0.1]*0.002``), which produced the published
results: preset ``thesis`` (the default). Table 5.1 prints other values: preset
``table-5.1``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ..core.errors import ScaraPinError
from ..core.validation import positive, suggestion

ROBOT_NAMES = ("rprr", "rrpr")
#: Largest payload [kg], gravity [m/s^2] and length [m] a robot accepts (beyond them the
#: dynamics overflow or describe no machine).
MAX_PAYLOAD_KG = 1e3
MAX_GRAVITY = 1e3
MAX_LENGTH_M = 1e3
#: Largest mass [kg] of a body and largest principal moment of inertia [kg m^2] accepted.
MAX_MASS_KG = 1e6
MAX_INERTIA = 1e6
PART_BOUNDS = {"mass": MAX_MASS_KG, "length": MAX_LENGTH_M, "izz": MAX_INERTIA}


@dataclass(frozen=True)
class Part:
    """One rigid part of the robot.

    Attributes
    ----------
    name : str
    mass : float, kg
    length : float, m (arm/forearm: axis-to-axis distance; slider/tool: height)
    com : float, m, horizontal distance of the centre of mass from the part's
        proximal joint axis, along the part (0 for slider and tool).
    izz : float, kg m^2, moment of inertia about the vertical axis through the COM.
    """

    name: str
    mass: float
    length: float
    com: float
    izz: float


@dataclass(frozen=True)
class RobotParams:
    """Everything that defines the physical robot, independent of the topology.

    Attributes
    ----------
    arm, slider, forearm, tool : Part
    d0 : float, m, height of the first joint axis above the floor.
    gravity : float, m/s^2, magnitude of gravity along -z.
    payload : float, kg, a point mass on the tool axis (added to the tool).
    preset : str, the name of the preset this set came from (informational).
    """

    arm: Part
    slider: Part
    forearm: Part
    tool: Part
    d0: float = 0.25
    gravity: float = 9.81
    payload: float = 0.0
    preset: str = "custom"

    def __post_init__(self) -> None:
        for part in self.parts:
            for field in ("mass", "length", "izz"):
                positive(getattr(part, field), f"part {part.name!r}: {field}",
                         high=PART_BOUNDS[field])
            if not (0.0 <= part.com <= part.length):
                raise ScaraPinError(
                    f"part {part.name!r}: com must lie in [0, length={part.length}], "
                    f"got {part.com!r}"
                )
        for field, high in (("d0", MAX_LENGTH_M), ("gravity", MAX_GRAVITY),
                            ("payload", MAX_PAYLOAD_KG)):
            positive(getattr(self, field), field, allow_zero=True, high=high)

    @property
    def parts(self) -> tuple[Part, Part, Part, Part]:
        """The parts in the order arm, slider, forearm, tool."""
        return (self.arm, self.slider, self.forearm, self.tool)

    @property
    def L1(self) -> float:
        """Arm length (first to elbow axis) [m]."""
        return self.arm.length

    @property
    def L3(self) -> float:
        """Forearm length (elbow to tool axis) [m]."""
        return self.forearm.length

    def replace(self, **changes) -> RobotParams:
        """A copy with some fields changed, e.g. ``params.replace(payload=1.0)``."""
        return dataclasses.replace(self, **changes)

    def scaled(self, *, mass: dict[str, float] | None = None,
               inertia: dict[str, float] | None = None) -> RobotParams:
        """A copy with each named part's mass and/or Izz multiplied by a factor."""
        mass = mass or {}
        inertia = inertia or {}
        unknown = (set(mass) | set(inertia)) - {p.name for p in self.parts}
        if unknown:
            raise ScaraPinError(
                f"unknown part(s) {sorted(unknown)}: expected arm, slider, forearm or tool"
            )
        new = {
            p.name: dataclasses.replace(
                p, mass=p.mass * mass.get(p.name, 1.0), izz=p.izz * inertia.get(p.name, 1.0)
            )
            for p in self.parts
        }
        return dataclasses.replace(self, **new)


def _preset(masses, izz, name) -> RobotParams:
    lengths = (0.25, 0.15, 0.25, 0.15)
    names = ("arm", "slider", "forearm", "tool")
    coms = (0.125, 0.0, 0.125, 0.0)
    parts = [Part(n, m, ln, c, i) for n, m, ln, c, i in zip(names, masses, lengths, coms, izz,
                                                            strict=True)]
    return RobotParams(*parts, preset=name)


PRESETS: dict[str, RobotParams] = {
    # Appendix code: robot.mass = [0.2 0.1 0.2 0.1]*20, robot.I = [1 0.1 1 0.1]*0.002.
    "thesis": _preset((4.0, 2.0, 4.0, 2.0), (0.002, 0.0002, 0.002, 0.0002), "thesis"),
    # Table 5.1 as printed.
    "table-5.1": _preset((0.4, 0.2, 0.2, 0.1), (0.002, 0.0002, 0.002, 0.002), "table-5.1"),
}

#: Gravity used by the published MATLAB code (``G(2,1) = 9.8*(m4+m3+m2)``).
PUBLISHED_GRAVITY = 9.8


def get_preset(name: str) -> RobotParams:
    """Return the named parameter preset (``thesis`` or ``table-5.1``).

    name : "thesis" or "table-5.1"
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise ScaraPinError(
            f"unknown preset {name!r}{suggestion(name, PRESETS)}: expected one of "
            f"{', '.join(PRESETS)}"
        ) from None
