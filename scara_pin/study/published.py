"""The study's published results, Tables 5.4-5.16 of the thesis, as printed.

Per trajectory (the study's linear I, II and circular I, II: ``linear-1`` ... ``circle-2``)
and controller (``pd``, ``pd-smc``, ``apd-smc``):

- :data:`JOINT_ERRORS`: (mean, SD) of the joint error e_j = q_ref,j - q_j per joint,
  [rad] for joints 1, 3, 4 and [m] for the slider, joint 2 (Tables 5.4, 5.7, 5.11, 5.14);
- :data:`TORQUES`: the signed maximum over time of u_j [N m; N for joint 2] (Tables 5.5,
  5.8, 5.12, 5.15; "maximum input torque": PD's joint 1 prints 0 because its torque
  stays negative, as the text says);
- :data:`TASK_ERRORS`: (mean, SD) of the end effector's error per axis x, y, z [m] in the
  code's frame (Tables 5.6, 5.9, 5.13, 5.16).

Where the print is garbled the reading is named: Table 5.7 prints "-3.822 x 10^- 4"
(read -3.822e-4), "1.56 x 10^- 4", "1.01 x 10^- 4" and "-1.63 x 10-4" (read with the
exponent -4); Table 5.9's header is shifted by one cell, and its six values per row are
read in the order of Table 5.6 (mean x, SD x, mean y, SD y, mean z, SD z).
"""

from __future__ import annotations

from dataclasses import dataclass

#: The trajectories and controllers of the tables, in their order.
TRAJECTORIES = ("linear-1", "linear-2", "circle-1", "circle-2")
CONTROLLERS = ("pd", "pd-smc", "apd-smc")
#: The table numbers per trajectory: (joint errors, torques, task errors).
TABLE_NUMBERS = {"linear-1": ("5.4", "5.5", "5.6"), "linear-2": ("5.7", "5.8", "5.9"),
                 "circle-1": ("5.11", "5.12", "5.13"), "circle-2": ("5.14", "5.15", "5.16")}
#: Units per joint (the slider is joint 2) and per axis.
JOINT_UNITS = ("rad", "m", "rad", "rad")
TORQUE_UNITS = ("N m", "N", "N m", "N m")
AXES = ("x", "y", "z")

JOINT_ERRORS: dict[str, dict[str, tuple[tuple[float, float], ...]]] = {
    "linear-1": {  # Table 5.4
        "pd": ((-0.0030, 0.0011), (0.0194, 0.0067), (3.81e-4, 0.0026), (-0.0010, 0.0023)),
        "pd-smc": ((-1.36e-4, 3.48e-5), (0.0017, 1.83e-4), (9.16e-5, 2.67e-4),
                   (2.45e-4, 3.26e-4)),
        "apd-smc": ((-2.23e-5, 3.84e-5), (1.67e-4, 3.75e-4), (2.3e-5, 1.33e-4),
                    (-1.06e-5, 1.2e-4)),
    },
    "linear-2": {  # Table 5.7
        "pd": ((-3.822e-4, 0.0025), (0.0234, 0.0092), (-0.0035, 0.0016), (-8.86e-4, 0.0024)),
        "pd-smc": ((-5.32e-5, 1.56e-4), (0.0037, 0.0012), (-1.63e-4, 2.60e-4),
                   (4.42e-5, 3.56e-4)),
        "apd-smc": ((-2.26e-5, 1.01e-4), (2.25e-4, 4.20e-4), (2.3e-5, 1.43e-4),
                    (-9.78e-5, 1.18e-4)),
    },
    "circle-1": {  # Table 5.11
        "pd": ((0.0010, 0.0015), (0.0205, 0.0080), (0.0010, 0.0012), (-9.72e-4, 0.0020)),
        "pd-smc": ((5.03e-5, 1.58e-4), (0.0025, 0.0013), (8.677e-5, 2.70e-4),
                   (2.84e-5, 2.91e-4)),
        "apd-smc": ((1.61e-5, 1.55e-4), (1.63e-4, 4.80e-4), (2.38e-5, 2.11e-4),
                    (-1.05e-5, 1.19e-4)),
    },
    "circle-2": {  # Table 5.14
        "pd": ((-0.0008, 0.0028), (0.0204, 0.0082), (-0.0023, 0.0315), (-0.0012, 0.0059)),
        "pd-smc": ((-0.0002, 0.0008), (0.0029, 0.0020), (-0.0002, 0.0011), (0.0000, 0.0047)),
        "apd-smc": ((0.0000, 0.0277), (0.0002, 0.0055), (-0.0045, 0.0008), (-0.0002, 0.0001)),
    },
}

TORQUES: dict[str, dict[str, tuple[float, ...]]] = {
    "linear-1": {"pd": (0.0, 91.53, 10.50, 9.97), "pd-smc": (10.27, 93.47, 13.39, 7.66),
                 "apd-smc": (19.47, 91.56, 21.58, 8.90)},  # Table 5.5
    "linear-2": {"pd": (11.344, 91.50, 9.96, 9.11), "pd-smc": (12.23, 92.92, 10.04, 7.70),
                 "apd-smc": (19.87, 90.96, 20.70, 8.92)},  # Table 5.8
    "circle-1": {"pd": (36.63, 116.331, 14.53, 10.56), "pd-smc": (36.48, 115.334, 13.45, 9.19),
                 "apd-smc": (25.46, 91.92, 13.84, 8.90)},  # Table 5.12
    "circle-2": {"pd": (87.2520, 133.5024, 53.2377, 7.7570),
                 "pd-smc": (56.1309, 133.3524, 43.9422, 8.0163),
                 "apd-smc": (182.6885, 92.4137, 101.0177, 8.8945)},  # Table 5.15
}

TASK_ERRORS: dict[str, dict[str, tuple[tuple[float, float], ...]]] = {
    "linear-1": {  # Table 5.6
        "pd": ((-7.34e-4, 2.58e-4), (0.1700, 0.0603), (0.0194, 0.0067)),
        "pd-smc": ((-3.44e-5, 3.75e-5), (-2.97e-5, 3.54e-5), (0.0017, 1.83e-4)),
        "apd-smc": ((-1.58e-6, 2.62e-5), (-8.10e-6, 2.20e-5), (1.67e-4, 3.75e-4)),
    },
    "linear-2": {  # Table 5.9
        "pd": ((-1.76e-4, 2.60e-4), (0.1800, 0.0603), (0.0234, 0.0092)),
        "pd-smc": ((-3.91e-5, 2.60e-5), (3.60e-5, 5.23e-5), (0.0037, 0.0012)),
        "apd-smc": ((-1.25e-5, 2.0e-5), (-7.07e-5, 3.30e-5), (2.25e-4, 4.20e-4)),
    },
    "circle-1": {  # Table 5.13
        "pd": ((2.18e-4, 3.09e-4), (0.2000, 0.0698), (0.0205, 0.0080)),
        "pd-smc": ((1.47e-5, 2.71e-5), (-3.74e-5, 8.76e-5), (0.0025, 0.0013)),
        "apd-smc": ((6.80e-6, 2.70e-5), (-1.75e-5, 6.67e-5), (1.63e-4, 4.80e-4)),
    },
    "circle-2": {  # Table 5.16
        "pd": ((1.84e-4, 9.91e-4), (0.1000, 0.1163), (0.0204, 0.0082)),
        "pd-smc": ((-7.85e-5, 1.69e-4), (-5.84e-5, 2.14e-4), (0.0029, 0.0020)),
        "apd-smc": ((-5.21e-5, 1.41e-4), (7.45e-6, 1.57e-4), (1.57e-4, 5.94e-4)),
    },
}


@dataclass(frozen=True)
class Figure:
    """One printed figure: where it is and what it measures.

    table : the table number ("5.4"); trajectory, controller : the run
    kind : "joint error", "torque" or "task error"
    quantity : "mean", "SD" or "max"; index : the joint (1-4) or axis ("x", "y", "z")
    value : as printed; unit : its unit
    """

    table: str
    trajectory: str
    controller: str
    kind: str
    quantity: str
    index: int | str
    value: float
    unit: str

    @property
    def label(self) -> str:
        """e.g. "mean e2", "max u4", "SD ey"."""
        if self.kind == "torque":
            return f"max u{self.index}"
        return f"{self.quantity} e{self.index}"


def figures() -> list[Figure]:
    """Every published figure of Tables 5.4-5.16, table by table, row by row."""
    out = []
    for traj in TRAJECTORIES:
        joint_t, torque_t, task_t = TABLE_NUMBERS[traj]
        for c in CONTROLLERS:
            for j, (mean, sd) in enumerate(JOINT_ERRORS[traj][c], start=1):
                out += [Figure(joint_t, traj, c, "joint error", q, j, v, JOINT_UNITS[j - 1])
                        for q, v in (("mean", mean), ("SD", sd))]
        for c in CONTROLLERS:
            out += [Figure(torque_t, traj, c, "torque", "max", j, v, TORQUE_UNITS[j - 1])
                    for j, v in enumerate(TORQUES[traj][c], start=1)]
        for c in CONTROLLERS:
            for a, (mean, sd) in zip(AXES, TASK_ERRORS[traj][c], strict=True):
                out += [Figure(task_t, traj, c, "task error", q, a, v, "m")
                        for q, v in (("mean", mean), ("SD", sd))]
    return out


__all__ = ["AXES", "CONTROLLERS", "Figure", "JOINT_ERRORS", "JOINT_UNITS", "TABLE_NUMBERS",
           "TASK_ERRORS", "TORQUES", "TORQUE_UNITS", "TRAJECTORIES", "figures"]
