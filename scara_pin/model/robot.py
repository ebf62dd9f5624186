"""Loading robots into Pinocchio: ``load_robot("rprr" | "rrpr" | path.urdf)``.

A :class:`Robot` bundles the Pinocchio ``model`` and ``data``, the end-effector
frame, the joint kinds, and, for the two SCARA topologies, the parameters and
the indices of the elbow and prismatic joints.
"""

from __future__ import annotations

import os
import site
import sysconfig
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..core.errors import ScaraPinError, ScaraPinTypeError
from ..core.validation import positive, suggestion
from .actuators import get_actuator_set
from .params import (
    MAX_GRAVITY,
    MAX_INERTIA,
    MAX_MASS_KG,
    MAX_PAYLOAD_KG,
    ROBOT_NAMES,
    RobotParams,
    get_preset,
)
from .urdf import urdf_string
from .urdf_check import check_urdf_file, silenced_stderr

#: Index in q of the elbow angle and of the prismatic joint, per topology.
ELBOW_INDEX = {"rprr": 2, "rrpr": 1}
PRISMATIC_INDEX = {"rprr": 1, "rrpr": 2}


@dataclass(frozen=True, eq=False)
class Robot:
    """A robot loaded into Pinocchio.

    Attributes
    ----------
    name : str, "rprr", "rrpr", or the URDF file stem for a generic robot.
    model : pinocchio.Model
    data : pinocchio.Data of the calling thread (each thread gets its own, made from
        ``model`` on its first use: no Data is shared between threads)
    ee_frame_id : int, index of the end-effector frame in ``model.frames``.
    joint_kinds : tuple of "revolute" | "prismatic", one per velocity DOF.
    params : RobotParams or None (generic URDF).
    urdf_xml : the URDF text the model was built from (for the viewer)
    source : where it came from: "rprr", "rrpr", or the URDF's absolute path
    actuators : the joints' actuators in joint order (:mod:`scara_pin.model.actuators`), or ()
    actuator_set : the name of their set, or None (ideal torque sources)
    """

    name: str
    model: pin.Model
    ee_frame_id: int
    joint_kinds: tuple[str, ...]
    params: RobotParams | None = None
    #: the URDF text the model was built from (for visual geometry)
    urdf_xml: str = field(default="", repr=False)
    #: "rprr", "rrpr", or the absolute path of the URDF file
    source: str = ""
    #: the joints' actuators (:mod:`scara_pin.model.actuators`), in joint order; () = ideal
    #: torque sources (the study's bare plant)
    actuators: tuple = ()
    #: the actuator set's name, or None
    actuator_set: str | None = None
    #: (nv,), cached for the validation fast path of the dynamics calls
    vector_shape: tuple[int] = field(init=False, repr=False)
    #: the per-thread pin.Data (see ``data``)
    _per_thread: threading.local = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "vector_shape", (self.model.nv,))
        object.__setattr__(self, "_per_thread", threading.local())

    @property
    def data(self) -> pin.Data:
        """This thread's pinocchio.Data of ``model`` (made on first use)."""
        local = self._per_thread
        try:
            return local.data
        except AttributeError:
            local.data = self.model.createData()
            return local.data

    def __getstate__(self) -> dict:  # pickling (process pools): the Data is remade
        state = dict(self.__dict__)
        state.pop("_per_thread", None)
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        object.__setattr__(self, "_per_thread", threading.local())

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def is_scara(self) -> bool:
        return self.name in ROBOT_NAMES and self.params is not None

    @property
    def elbow_index(self) -> int:
        """Index in q of the elbow angle (theta3 for rprr, theta2 for rrpr)."""
        self._require_scara("elbow_index")
        return ELBOW_INDEX[self.name]

    @property
    def prismatic_index(self) -> int:
        """Index in q of the vertical prismatic joint (d2 for rprr, d3 for rrpr)."""
        self._require_scara("prismatic_index")
        return PRISMATIC_INDEX[self.name]

    def _require_scara(self, what: str) -> None:
        if not self.is_scara:
            raise ScaraPinError(f"{what} is defined only for the SCARA robots rprr and rrpr, "
                                f"not for {self.name!r}")

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The URDF names of the joints, in the order of q."""
        return tuple(self.model.names[1:])

    @property
    def joint_units(self) -> tuple[str, ...]:
        """The unit of each joint coordinate: "rad" (revolute) or "m" (prismatic)."""
        return tuple(joint_unit(k) for k in self.joint_kinds)

    @property
    def joint_symbols(self) -> tuple[str, ...]:
        """The symbol of each joint coordinate (:func:`joint_symbols`)."""
        return joint_symbols(self.name, self.joint_names, self.joint_units)

    @property
    def joint_labels(self) -> list[str]:
        """'theta1 [rad]', 'd2 [m]', ... (:func:`joint_labels`)."""
        return joint_labels(self.name, self.joint_names, self.joint_units)

    def fresh_data(self) -> pin.Data:
        """A new Pinocchio Data for this model (for use in another thread)."""
        return self.model.createData()


def joint_unit(kind: str) -> str:
    """The unit of a joint coordinate: "m" for a prismatic joint, else "rad"."""
    return "m" if kind == "prismatic" else "rad"


def force_unit(unit: str) -> str:
    """The unit of the generalized force of a joint whose coordinate is in ``unit``:
    "N" for a joint in m (prismatic), else "N m"."""
    return "N" if unit == "m" else "N m"


def joint_symbols(robot: str, names: Sequence[str], units: Sequence[str]) -> tuple[str, ...]:
    """The symbols of the joint coordinates: the study's theta_j and d_j (theta1, d2,
    theta3, theta4 for rprr) for the SCARAs, the URDF joint names for any other robot."""
    if robot in ROBOT_NAMES:
        return tuple(f"{'d' if u == 'm' else 'theta'}{j}"
                     for j, u in enumerate(units, start=1))
    return tuple(names)


def joint_labels(robot: str, names: Sequence[str], units: Sequence[str]) -> list[str]:
    """'theta1 [rad]', 'd2 [m]', ... (``elbow [rad]`` for a URDF joint named elbow)."""
    return [f"{s} [{u}]" for s, u in zip(joint_symbols(robot, names, units), units,
                                         strict=True)]


def example_robot_data_dir() -> Path:
    """The ``robots`` folder of the installed example-robot-data wheel (data only, no module)."""
    roots = [sysconfig.get_paths()["purelib"], *site.getsitepackages()]
    for root in roots:
        candidate = Path(root) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if candidate.is_dir():
            return candidate
    raise ScaraPinError("example-robot-data is not installed: pip install example-robot-data")


#: Robots of example-robot-data by name: (package folder, URDF file).
EXAMPLE_ROBOTS = {
    "ur3": ("ur_description", "ur3_robot.urdf"),
    "ur5": ("ur_description", "ur5_robot.urdf"),
    "ur10": ("ur_description", "ur10_robot.urdf"),
    "double_pendulum": ("double_pendulum_description", "double_pendulum.urdf"),
}


def example_robot_urdf(name: str) -> Path:
    """The URDF path of an example-robot-data robot named in :data:`EXAMPLE_ROBOTS`."""
    folder, file = EXAMPLE_ROBOTS[name]
    path = example_robot_data_dir() / folder / "urdf" / file
    if not path.is_file():
        raise ScaraPinError(f"example-robot-data has no {path}; is version 6 installed?")
    return path


def joint_range(model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) joint limits, with [-pi, pi] where the URDF sets none (lower >= upper)
    and clipped to [-pi, pi] for revolute joints' samples."""
    lo = np.array(model.lowerPositionLimit, dtype=float)
    hi = np.array(model.upperPositionLimit, dtype=float)
    unset = ~(lo < hi) | ~np.isfinite(lo) | ~np.isfinite(hi)
    lo[unset], hi[unset] = -np.pi, np.pi
    return lo, hi


def check_inertias(model: pin.Model) -> None:
    """Refuse physically invalid bodies: mass <= 0 (on a moving body) or above
    MAX_MASS_KG, an inertia that is not positive definite or above MAX_INERTIA, or one
    that breaks the triangle inequality (I_xx + I_yy >= I_zz and its permutations),
    naming the link."""
    if model.nv == 0:
        raise ScaraPinError("the URDF has no moving joint (nv = 0); scara-pin simulates "
                            "robots with at least one revolute or prismatic joint")
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        name = model.names[j]
        m = float(inertia.mass)
        if not np.isfinite(m) or m <= 0 or m > MAX_MASS_KG:
            raise ScaraPinError(f"the body moved by joint {name!r} has mass {m:g} kg; "
                                f"a mass must be > 0 and at most {MAX_MASS_KG:g} kg")
        Ic = np.asarray(inertia.inertia)
        eig = np.linalg.eigvalsh(0.5 * (Ic + Ic.T)) if np.isfinite(Ic).all() else [np.nan]
        if not np.all(np.isfinite(eig)) or min(eig) <= 0 or max(eig) > MAX_INERTIA:
            raise ScaraPinError(f"the body moved by joint {name!r} has an inertia tensor that "
                                f"is not positive definite and at most {MAX_INERTIA:g} kg m^2 "
                                f"(principal moments {np.round(eig, 9)})")
        a, b, c = sorted(eig)
        if a + b < c * (1 - 1e-9):
            raise ScaraPinError(f"the body moved by joint {name!r} has principal moments "
                                f"{a:.3g}, {b:.3g}, {c:.3g} kg m^2, which break the triangle "
                                "inequality (no rigid body has them)")


def _joint_kinds(model: pin.Model) -> tuple[str, ...]:
    kinds = []
    for joint in model.joints[1:]:
        short = joint.shortname()
        if joint.nv != 1 or joint.nq != 1:
            raise ScaraPinError(
                f"joint of type {short} has nq={joint.nq}, nv={joint.nv}; scara-pin handles "
                "1-DOF joints only (use 'revolute' or 'prismatic', not 'continuous')"
            )
        kinds.append("prismatic" if short.startswith("JointModelP") else "revolute")
    return tuple(kinds)


def as_robot(robot, name: str = "robot") -> Robot:
    """``robot`` if it is a :class:`Robot`; a name or anything else is refused with the
    call that makes one."""
    if isinstance(robot, Robot):
        return robot
    hint = f" (load it first: sp.load_robot({robot!r}))" if isinstance(robot, str) else ""
    raise ScaraPinTypeError(f"{name} must be a Robot from sp.load_robot(...), got "
                            f"{type(robot).__name__}{hint}")


def load_robot(
    name: str | Path,
    *,
    params: RobotParams | None = None,
    preset: str = "thesis",
    payload: float | None = None,
    gravity: float | None = None,
    ee_frame: str | None = None,
    actuators=None,
) -> Robot:
    """Load a SCARA topology or any URDF into Pinocchio.

    Also takes the robots of example-robot-data by name (:data:`EXAMPLE_ROBOTS`:
    "ur5", "double_pendulum", ...). A URDF whose bodies are physically invalid
    (mass <= 0, inertia not positive definite or breaking the triangle inequality)
    is refused, naming the link.

    Parameters
    ----------
    name : "rprr" (the variant), "rrpr" (the standard SCARA), or a path to a URDF.
    params : RobotParams, optional; default: the preset ``preset``.
    preset : "thesis" (code values, default) or "table-5.1".
    payload : float, kg, optional point mass on the tool axis (overrides params).
    gravity : float, m/s^2, optional magnitude of gravity along -z (overrides params).
    ee_frame : str, frame name of the end effector for a generic URDF
        (default: the last frame of the model).
    actuators : the name of an actuator set (:data:`~scara_pin.model.actuators.ACTUATOR_SETS`)
        or an ActuatorSet, for rprr and rrpr: their reflected rotor inertias go into
        ``model.armature``; None = ideal torque sources (the study's bare plant).
    """
    if not isinstance(name, (str, Path)):
        raise TypeError(f"load_robot: name must be a robot name or a URDF path, "
                        f"got {type(name).__name__}")
    if str(name) in EXAMPLE_ROBOTS:
        name = example_robot_urdf(str(name))
    if payload is not None:
        payload = positive(payload, "payload [kg]", allow_zero=True, high=MAX_PAYLOAD_KG)
    if gravity is not None:
        gravity = positive(gravity, "gravity [m/s^2]", allow_zero=True, high=MAX_GRAVITY)
    if str(name) in ROBOT_NAMES:
        topology = str(name)
        p = params if params is not None else get_preset(preset)
        if payload is not None:
            p = p.replace(payload=payload)
        if gravity is not None:
            p = p.replace(gravity=gravity)
        xml = urdf_string(topology, p)
        model = pin.buildModelFromXML(xml)
        model.gravity.linear = np.array([0.0, 0.0, -p.gravity])
        frame_name = "ee"
        params_out: RobotParams | None = p
        source = topology
    else:
        path = Path(name)
        if path.suffix.lower() != ".urdf" or not path.is_file():
            raise ScaraPinError(
                f"unknown robot {str(name)!r}"
                f"{suggestion(name, ('rprr', 'rrpr', *EXAMPLE_ROBOTS))}: expected 'rprr', "
                "'rrpr', one of "
                f"{', '.join(EXAMPLE_ROBOTS)} (example-robot-data) or the path of an "
                "existing .urdf file"
            )
        if params is not None or payload is not None:
            raise ScaraPinError("params and payload apply to 'rprr' and 'rrpr' only")
        xml = check_urdf_file(path)
        try:
            with silenced_stderr():  # urdfdom's own lines: ours is the one message
                model = pin.buildModelFromXML(xml)
        except Exception as exc:  # pinocchio raises plain RuntimeError/ValueError
            raise ScaraPinError(f"could not load URDF {str(path)!r}: "
                                f"{str(exc).strip().splitlines()[0] if str(exc) else exc!r}"
                                ) from None
        check_inertias(model)
        if gravity is not None:
            model.gravity.linear = np.array([0.0, 0.0, -gravity])
        source = os.path.abspath(path)
        topology = path.stem
        frame_name = ee_frame or model.frames[len(model.frames) - 1].name
        params_out = None
    if not model.existFrame(frame_name):
        raise ScaraPinError(f"frame {frame_name!r} not in the model; pick one of "
                            f"{[f.name for f in model.frames]}")
    robot = Robot(
        name=topology,
        model=model,
        ee_frame_id=model.getFrameId(frame_name),
        joint_kinds=_joint_kinds(model),
        params=params_out,
        urdf_xml=xml,
        source=source,
    )
    if actuators is None:
        return robot
    chosen = get_actuator_set(actuators)
    per_joint = chosen.for_robot(robot)
    for j, a in enumerate(per_joint):
        if a.transmission.prismatic != (robot.joint_kinds[j] == "prismatic"):
            raise ScaraPinError(f"actuator set {chosen.name!r}: joint {j + 1} of "
                                f"{robot.name} is {robot.joint_kinds[j]}, its "
                                "transmission is not")
    model.armature = np.array([a.armature for a in per_joint])
    return Robot(name=topology, model=model, ee_frame_id=robot.ee_frame_id,
                 joint_kinds=robot.joint_kinds, params=params_out, urdf_xml=xml,
                 source=source, actuators=per_joint, actuator_set=chosen.name)
