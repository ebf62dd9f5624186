"""Models: the two robots' parameters, DH tables, URDF joint trees and poses."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from scara_pin.core.document import Section, Text
from scara_pin.model.params import PRESETS, PUBLISHED_GRAVITY, get_preset
from scara_pin.model.robot import load_robot
from scara_pin.model.urdf import LINK_HEIGHT, inertia_tensor

POSES = {  # (theta1, elbow, stroke, theta4); stroke and elbow go to each robot's joint
    "home": (0.0, 0.0, 0.0, 0.0),
    "pose A": (0.6, 1.2, 0.10, 0.0),
    "pose B": (-0.9, -1.8, -0.05, 0.0),
}


def configuration(robot, pose):
    t1, te, d, t4 = pose
    q = np.zeros(4)
    q[0], q[robot.elbow_index], q[robot.prismatic_index], q[3] = t1, te, d, t4
    return q


def joint_points(robot, q):
    """Floor point under the base, every joint origin and the tool tip (N, 3) [m]."""
    m, d = robot.model, robot.data
    pin.forwardKinematics(m, d, q)
    pin.updateFramePlacements(m, d)
    pts = [np.zeros(3)] + [d.oMi[i].translation.copy() for i in range(1, m.njoints)]
    pts.append(d.oMf[robot.ee_frame_id].translation.copy())
    return np.array(pts)


#: The model's parameters the section quotes (the code's preset, both robots).
P = get_preset("thesis")


def build(ctx) -> Section:
    sec = Section("models", "1. Models")
    parameters(ctx, sec)
    dh_tables(ctx, sec)
    joint_trees(ctx, sec)
    poses_figure(ctx, sec)
    return sec


def parameters(ctx, sec: Section) -> None:
    """Table parameters (both presets, part by part) and the words on the parts' inertia."""
    rows = []
    for name, p in PRESETS.items():
        for part in p.parts:
            h = LINK_HEIGHT if part.name in ("arm", "forearm") else part.length
            ixx = inertia_tensor(part, h)[0, 0]
            rows.append([name, part.name, part.mass, part.length, part.com, part.izz, ixx])
    t = ctx.table("parameters", ["preset", "part", "mass [kg]", "length [m]",
                                 "COM from proximal axis [m]", "Izz [kg m^2]",
                                 "Ixx = Iyy (URDF) [kg m^2]"], rows,
                  "parameter presets; 'thesis' (the appendix code's values, which produced "
                  "the published results) is the default, 'table-5.1' is what Table 5.1 prints")
    sec.add(Text(
        "Both robots are built from the same four parts; only the order of joints 2 and 3 "
        "differs. The variant `rprr` is base -R- arm -P- slider -R- forearm -R- tool; the "
        "standard `rrpr` is base -R- arm -R- forearm -P- slider -R- tool. The first axis is "
        f"at d0 = {P.d0:g} m, gravity acts along -z (g = {P.gravity:g} m/s^2; the study's "
        f"code uses {PUBLISHED_GRAVITY:g}, the `published` conventions)."))
    sec.add(t)
    sec.add(Text(
        "Only Izz enters these dynamics (every axis is vertical). The published Izz are far "
        "below a uniform bar's (4 kg over 0.25 m gives m L^2/12 = 0.021 kg m^2 against 0.002), "
        "so each URDF part carries the tensor of the solid cylinder about its own axis with "
        "that Izz: Ixx = Iyy = Izz/2 + m h^2/12, which is physically valid (MuJoCo's triangle "
        "inequality holds)."))


def dh_tables(ctx, sec: Section) -> None:
    """Tables dh_rprr and dh_rrpr: the DH parameters of both robots."""
    a1, a3 = f"L1 = {P.L1:g}", f"L3 = {P.L3:g}"
    dh = {"rprr": [["1", a1, 0, 0, "theta1"], ["2", 0, 0, "d2", 0],
                   ["3", a3, 0, 0, "theta3"], ["4", 0, 0, 0, "theta4"]],
          "rrpr": [["1", a1, 0, 0, "theta1"], ["2", a3, 0, 0, "theta2"],
                   ["3", 0, 0, "d3", 0], ["4", 0, 0, 0, "theta4"]]}
    for name, rows in dh.items():
        origin = "Table 3.1" if name == "rprr" else "the same convention; the thesis prints none"
        sec.add(ctx.table(f"dh_{name}", ["frame", "a_i [m]", "alpha_i", "d_i [m]", "theta_i"],
                          rows, f"DH parameters of {name} ({origin}); the base frame sits at "
                          "height d0 above the floor"))


def joint_trees(ctx, sec: Section) -> None:
    """Tables joint_tree_rprr and joint_tree_rrpr: the URDF joint trees as Pinocchio reads
    them."""
    for name in ("rprr", "rrpr"):
        robot = load_robot(name)
        m = robot.model
        rows = []
        for j in range(1, m.njoints):
            rows.append([m.names[j], robot.joint_kinds[j - 1], m.names[m.parents[j]],
                         np.round(m.jointPlacements[j].translation, 4).tolist(),
                         [round(float(m.lowerPositionLimit[j - 1]), 3),
                          round(float(m.upperPositionLimit[j - 1]), 3)]])
        rows.append(["ee (frame)", "fixed", m.names[m.frames[robot.ee_frame_id].parentJoint],
                     np.round(m.frames[robot.ee_frame_id].placement.translation, 4).tolist(),
                     "-"])
        sec.add(ctx.table(f"joint_tree_{name}", ["joint", "kind", "parent", "origin [m]",
                                                 "limits [rad or m]"], rows,
                          f"URDF joint tree of {name} (urdf/scara_{name}.urdf), all axes +z"))


def poses_figure(ctx, sec: Section) -> None:
    """Figure robot_poses: both robots in three poses."""
    def draw(fig):
        for k, name in enumerate(("rprr", "rrpr")):
            robot = load_robot(name)
            ax = fig.add_subplot(1, 2, k + 1, projection="3d")
            for (label, pose), color in zip(POSES.items(), ("k", "tab:orange", "tab:blue"),
                                            strict=True):
                pts = joint_points(robot, configuration(robot, pose))
                ax.plot(*pts.T, "-o", color=color, label=label, ms=3)
            ax.set_title(f"{name} ({'variant' if name == 'rprr' else 'standard'})")
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
            ax.set_zlabel("z [m]")
            ax.set_xlim(-0.5, 0.5)
            ax.set_ylim(-0.5, 0.5)
            ax.set_zlim(0, 0.5)
            ax.legend(fontsize=7)

    sec.add(ctx.figure("robot_poses", draw, "the two robots in three poses (joint origins "
                       "and tool tip; URDF frame). Same planar geometry, the slider sits at "
                       "the elbow (rprr) or at the tool (rrpr)", size=(10, 4.5)))
