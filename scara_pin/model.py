"""Loading robots into Pinocchio: ``load_robot("rprr" | "rrpr" | path.urdf)``.

A :class:`Robot` bundles the Pinocchio ``model`` and ``data``, the end-effector
frame, the joint kinds, and, for the two SCARA topologies, the parameters and
the indices of the elbow and prismatic joints.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from .params import ROBOT_NAMES, RobotParams, ScaraPinError, get_preset
from .urdf import urdf_string

#: Index in q of the elbow angle and of the prismatic joint, per topology.
ELBOW_INDEX = {"rprr": 2, "rrpr": 1}
PRISMATIC_INDEX = {"rprr": 1, "rrpr": 2}


@dataclass(frozen=True, eq=False)
class Robot:
    """A robot loaded into Pinocchio.

    Attributes
    ----------
    name : str, "rprr", "rrpr", or the URDF file stem for a generic robot.
    model, data : pinocchio.Model, pinocchio.Data
    ee_frame_id : int, index of the end-effector frame in ``model.frames``.
    joint_kinds : tuple of "revolute" | "prismatic", one per velocity DOF.
    params : RobotParams or None (generic URDF).
    """

    name: str
    model: pin.Model
    data: pin.Data
    ee_frame_id: int
    joint_kinds: tuple[str, ...]
    params: RobotParams | None = None
    #: the URDF text the model was built from (for visual geometry)
    urdf_xml: str = field(default="", repr=False)
    #: (nv,), cached for the validation fast path of the dynamics calls
    vector_shape: tuple[int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "vector_shape", (self.model.nv,))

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

    def fresh_data(self) -> pin.Data:
        """A new Pinocchio Data for this model (for use in another thread)."""
        return self.model.createData()


def example_robot_data_dir() -> Path:
    """The ``robots`` folder of the installed example-robot-data wheel (data only, no module)."""
    import site
    import sysconfig

    roots = [sysconfig.get_paths()["purelib"], *site.getsitepackages()]
    for root in roots:
        candidate = Path(root) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if candidate.is_dir():
            return candidate
    raise ScaraPinError("example-robot-data is not installed: pip install example-robot-data")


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


def load_robot(
    name: str | Path,
    *,
    params: RobotParams | None = None,
    preset: str = "thesis",
    payload: float | None = None,
    gravity: float | None = None,
    ee_frame: str | None = None,
) -> Robot:
    """Load a SCARA topology or any URDF into Pinocchio.

    Parameters
    ----------
    name : "rprr" (the variant), "rrpr" (the standard SCARA), or a path to a URDF.
    params : RobotParams, optional; default: the preset ``preset``.
    preset : "thesis" (code values, default) or "table-5.1".
    payload : float, kg, optional point mass on the tool axis (overrides params).
    gravity : float, m/s^2, optional magnitude of gravity along -z (overrides params).
    ee_frame : str, frame name of the end effector for a generic URDF
        (default: the last frame of the model).
    """
    if str(name) in ROBOT_NAMES:
        topology = str(name)
        p = params if params is not None else get_preset(preset)
        if payload is not None:
            p = p.replace(payload=float(payload))
        if gravity is not None:
            p = p.replace(gravity=float(gravity))
        xml = urdf_string(topology, p)
        model = pin.buildModelFromXML(xml)
        model.gravity.linear = np.array([0.0, 0.0, -p.gravity])
        frame_name = "ee"
        params_out: RobotParams | None = p
    else:
        path = Path(name)
        if path.suffix.lower() != ".urdf" or not path.is_file():
            raise ScaraPinError(
                f"unknown robot {str(name)!r}: expected 'rprr', 'rrpr' or the path of an "
                "existing .urdf file"
            )
        if params is not None or payload is not None:
            raise ScaraPinError("params and payload apply to 'rprr' and 'rrpr' only")
        try:
            xml = path.read_text()
            model = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # pinocchio raises plain RuntimeError/ValueError
            raise ScaraPinError(f"could not load URDF {str(path)!r}: {exc}") from None
        if gravity is not None:
            model.gravity.linear = np.array([0.0, 0.0, -float(gravity)])
        topology = path.stem
        frame_name = ee_frame or model.frames[len(model.frames) - 1].name
        params_out = None
    if not model.existFrame(frame_name):
        raise ScaraPinError(f"frame {frame_name!r} not in the model; pick one of "
                            f"{[f.name for f in model.frames]}")
    return Robot(
        name=topology,
        model=model,
        data=model.createData(),
        ee_frame_id=model.getFrameId(frame_name),
        joint_kinds=_joint_kinds(model),
        params=params_out,
        urdf_xml=xml,
    )
