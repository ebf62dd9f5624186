"""Variant versus standard dynamics: structure, gravity, workspace maps, singularities, torques."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from scara_pin.core.document import Section, Text
from scara_pin.dynamics.terms import inverse_dynamics, mcg
from scara_pin.dynamics.workspace import workspace_scan
from scara_pin.model.kinematics import ik, singular_elbow_angles
from scara_pin.model.robot import load_robot
from scara_pin.motion.trajectory import STUDY_TRAJECTORIES, make_reference
from scara_pin.study.thesis import sample_states

ROBOTS = ("rprr", "rrpr")


@functools.cache
def symbols(name: str) -> tuple[str, ...]:
    """theta1, d2, theta3, theta4 (rprr) or theta1, theta2, d3, theta4 (rrpr)."""
    return load_robot(name).joint_symbols


def dependence(robot, n=40, seed=0):
    """For each entry of M, C, G: zero, constant, or the joint variables it depends on."""
    q, dq = sample_states(robot, n, seed=seed)
    M, C, G = mcg(robot, q, dq)
    h = 1e-6
    out = {}
    for name, base in (("M", M), ("C", C), ("G", G)):
        deps = np.zeros(base.shape[1:] + (4,), dtype=bool)
        for k in range(4):
            dq_k = np.zeros(4)
            dq_k[k] = h
            Mp, Cp, Gp = mcg(robot, q + dq_k, dq)
            shifted = {"M": Mp, "C": Cp, "G": Gp}[name]
            deps[..., k] = np.abs(shifted - base).max(axis=0) > 1e-9
        if name == "C":  # C is linear in dq: name the velocities it contains
            vel = np.zeros(base.shape[1:] + (4,), dtype=bool)
            for k in range(4):
                dv = dq.copy()
                dv[:, k] += 1.0
                _, Cv, _ = mcg(robot, q, dv)
                vel[..., k] = np.abs(Cv - base).max(axis=0) > 1e-9
        for idx in np.ndindex(base.shape[1:]):
            vals = base[(slice(None), *idx)]
            if np.abs(vals).max() < 1e-12:
                label = "0"
            else:
                qs = [symbols(robot.name)[k] for k in range(4) if deps[idx][k]]
                label = "f(" + ", ".join(qs) + ")" if qs else f"{vals[0]:.4g}"
                if name == "C":
                    vs = ["d" + symbols(robot.name)[k] for k in range(4) if vel[idx][k]]
                    label = ("f(" + ", ".join(qs + vs) + ")") if qs or vs else label
            out[(name, idx)] = label
    return out


def torque_profile(robot, traj_name, n=2001):
    ref = make_reference(robot, traj_name, warn=False)
    t = np.linspace(0.0, ref.duration, n)
    q, dq, ddq = ref.evaluate(t)
    tau = inverse_dynamics(robot, q, dq, ddq)
    return t, tau, dq


def build(ctx) -> Section:
    sec = Section("dynamics", "3. Variant versus standard dynamics")
    robots = {name: load_robot(name) for name in ROBOTS}
    structure(ctx, sec, robots)
    grav = gravity(ctx, sec)
    ws, planar_max = workspace(ctx, sec, robots)
    singularities(ctx, sec, robots)
    rows = inverse_dynamics_along_the_paths(ctx, sec, robots)
    words(ctx, sec, comparison(grav, ws, rows, planar_max))
    return sec


def structure(ctx, sec: Section, robots: dict) -> None:
    """Table structure: each non-zero entry of M, C, G of both robots, by what it depends on."""
    deps = {name: dependence(r) for name, r in robots.items()}
    rows = []
    for key in deps["rprr"]:
        a, b = deps["rprr"][key], deps["rrpr"][key]
        if a == "0" and b == "0":
            continue
        name, idx = key
        rows.append([name, ",".join(str(i + 1) for i in idx), a, b])
    sec.add(Text(
        "Structure of M(q), C(q, dq) and G(q), found numerically (finite differences of "
        "Pinocchio's terms): each non-zero entry is shown as a constant or as a function of "
        "the joint variables it depends on. Entries that are zero for both robots are omitted."))
    sec.add(ctx.table("structure", ["term", "entry", "rprr (variant)", "rrpr (standard)"], rows,
                      "structure of the dynamics; q = (theta1, d2, theta3, theta4) for rprr, "
                      "(theta1, theta2, d3, theta4) for rrpr"))


def gravity(ctx, sec: Section):
    """Table gravity: the prismatic joint's gravity load of both robots, both presets."""
    rows = []
    for preset in ("thesis", "table-5.1"):
        for name in ROBOTS:
            r = load_robot(name, preset=preset)
            G = mcg(r, np.zeros(4), np.zeros(4))[2]
            k = r.prismatic_index
            rows.append([preset, name, symbols(name)[k], G[k] / 9.81, G[k],
                         float(np.abs(np.delete(G, k)).max())])
    grav = ctx.table("gravity", ["preset", "robot", "prismatic joint", "lifted mass [kg]",
                                 "G on it [N]", "max |G| on the others"], rows,
                     "gravity load of the prismatic joint (g = 9.81); it is constant, and zero "
                     "on every revolute joint")
    sec.add(grav)
    return grav


def workspace(ctx, sec: Section, robots: dict):
    """Table and figure workspace: M's ranges and conditioning over the reachable
    workspace; returns the table and each robot's largest revolute-block eigenvalue."""
    n = 31 if ctx.quick else 81
    scans = {name: workspace_scan(r, n=n) for name, r in robots.items()}
    rows = []
    planar_max, maps = {}, {}
    for name, s in scans.items():
        r = robots[name]
        X, Y = np.meshgrid(s.x, s.y)
        pts = np.column_stack([X[s.reachable], Y[s.reachable], np.full(s.reachable.sum(), s.z)])
        M = mcg(r, ik(r, pts), np.zeros((len(pts), 4)))[0]
        rev = [0, r.elbow_index, 3]
        eig = np.linalg.eigvalsh(M[:, rev][:, :, rev])
        planar_max[name] = eig[:, -1].max()
        cond_map = np.full(s.reachable.shape, np.nan)
        cond_map[s.reachable] = eig[:, -1] / eig[:, 0]
        eig_map = np.full(s.reachable.shape, np.nan)
        eig_map[s.reachable] = eig[:, -1]
        maps[name] = {"cond_rev": cond_map, "eig_rev": eig_map,
                      "manipulability": s.manipulability}
        rows.append([name, M[:, 0, 0].min(), M[:, 0, 0].max(), eig[:, -1].min(),
                     eig[:, -1].max(), (eig[:, -1] / eig[:, 0]).min(),
                     (eig[:, -1] / eig[:, 0]).max(), M[0, r.prismatic_index, r.prismatic_index],
                     np.nanmax(s.manipulability)])
    ws = ctx.table("workspace", ["robot", "M11 min [kg m^2]", "M11 max [kg m^2]",
                                 "max eig(M_rev) min [kg m^2]", "max eig(M_rev) max [kg m^2]",
                                 "cond(M_rev) min", "cond(M_rev) max",
                                 "M of the prismatic joint [kg]", "max manipulability [m^2]"],
                   rows, f"ranges over the reachable workspace ({n} x {n} grid at z = d0, elbow "
                   "+1); M_rev is the 3x3 block of the revolute joints (the prismatic joint is "
                   "decoupled: its row of M holds only the lifted mass) [kg m^2]")
    sec.add(ws)

    def draw_maps(fig):
        fields = [("cond_rev", "cond(M_rev)", "viridis", True),
                  ("manipulability", "manipulability [m^2]", "cividis", False),
                  ("eig_rev", "max eig(M_rev) [kg m^2]", "plasma", False)]
        fig.set_layout_engine("constrained")  # no colour bar over a neighbour's label
        scales = {}
        for key, _, _, log in fields:  # compared panels share one colour scale
            both = [np.log10(maps[n][key]) if log else maps[n][key] for n in ROBOTS]
            scales[key] = (min(np.nanmin(b) for b in both), max(np.nanmax(b) for b in both))
        for i, name in enumerate(ROBOTS):
            s = scans[name]
            for j, (key, label, cmap, log) in enumerate(fields):
                ax = fig.add_subplot(2, 3, 3 * i + j + 1)
                data = maps[name][key]
                data = np.log10(data) if log else data
                im = ax.imshow(data, origin="lower", cmap=cmap, vmin=scales[key][0],
                               vmax=scales[key][1], extent=[s.x[0], s.x[-1], s.y[0], s.y[-1]])
                ax.set_title(f"{name}: {'log10 ' if log else ''}{label}", fontsize=9)
                ax.set_xlabel("x [m]", fontsize=8)
                ax.set_ylabel("y [m]", fontsize=8)
                fig.colorbar(im, ax=ax, shrink=0.8)

    sec.add(ctx.figure("workspace_maps", draw_maps,
                       "conditioning over the workspace (URDF frame, z = d0): condition number "
                       "and largest eigenvalue of the revolute block M_rev of M, and the "
                       "manipulability of the task Jacobian",
                       size=(12, 7)))
    return ws, planar_max


def singularities(ctx, sec: Section, robots: dict) -> None:
    """Table singularities: the elbow angles where det J = 0, found numerically."""
    rows = []
    for name, r in robots.items():
        roots = singular_elbow_angles(r)
        rows.append([name, symbols(name)[r.elbow_index],
                     ", ".join(f"{x:+.6f}" for x in roots),
                     "r = L1 + L3 = 0.5 m (outer boundary) and r = |L1 - L3| = 0 (base axis)"])
    sec.add(ctx.table("singularities", ["robot", "elbow joint", "det J = 0 at [rad]",
                                        "where"], rows,
                      "singular sets, found numerically (Brent's method on det J along the "
                      "elbow angle); both robots: elbow = 0, +-pi (Eq. 3.11), det J = "
                      "-+L1 L3 sin(elbow)"))


def inverse_dynamics_along_the_paths(ctx, sec: Section, robots: dict) -> list[list]:
    """Table and figure inverse_dynamics: the torques each robot needs on each study
    path; returns the table's rows."""
    rows = []
    profiles = {}
    for traj in STUDY_TRAJECTORIES:
        for name, r in robots.items():
            t, tau, dq = torque_profile(r, traj)
            profiles[(traj, name)] = (t, tau)
            power = np.abs(tau * dq).sum(axis=1)
            energy = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t)))
            rows.append([traj, name, *np.abs(tau).max(axis=0), *np.sqrt((tau**2).mean(axis=0)),
                         energy])
    cols = ["trajectory", "robot"] + [f"peak |tau{j}|" for j in range(1, 5)] + \
        [f"RMS tau{j}" for j in range(1, 5)] + ["sum |work| [J]"]
    idt = ctx.table("inverse_dynamics", cols, rows,
                    "torques [N m, N] each robot needs to follow each study trajectory exactly "
                    "(RNEA on the analytic reference, no friction, g = 9.81); joint order as "
                    "each robot's q")
    sec.add(idt)

    def draw_torques(fig):
        fig.set_layout_engine("constrained")  # axis labels clear of the next row's titles
        for i, traj in enumerate(("linear-1", "circle-1")):
            for j, name in enumerate(ROBOTS):
                ax = fig.add_subplot(2, 2, 2 * i + j + 1)
                t, tau = profiles[(traj, name)]
                for k in range(4):
                    ax.plot(t, tau[:, k], label=symbols(name)[k])
                ax.set_title(f"{name}, {traj}", fontsize=9)
                ax.set_xlabel("t [s]", fontsize=8)
                ax.set_ylabel("tau [N m, N]", fontsize=8)
                ax.legend(fontsize=7)

    sec.add(ctx.figure("inverse_dynamics_torques", draw_torques,
                       "inverse-dynamics torques along linear-1 and circle-1", size=(11, 7)))
    return rows


@dataclass(frozen=True)
class Comparison:
    """The figures the section's words quote, from its tables.

    g_v, g_s : the variant's and the standard's gravity load on the slider [N]
    w_v, w_s : their |work| summed over the study paths [J]
    peak1 : robot -> the largest joint-1 torque on the study paths [N m]
    m11, m11_min : robot -> M11's largest and smallest value over the workspace [kg m^2]
    paths_v : the study paths on which the variant needs the larger joint-1 peak
    planar_max : robot -> the revolute block's largest eigenvalue [kg m^2]
    """

    g_v: float
    g_s: float
    w_v: float
    w_s: float
    peak1: dict
    m11: dict
    m11_min: dict
    paths_v: int
    planar_max: dict


def comparison(grav, ws, rows: list[list], planar_max: dict) -> Comparison:
    """The :class:`Comparison` of tables gravity, workspace and inverse_dynamics (its
    ``rows``)."""
    g_v, g_s = grav.rows[0][4], grav.rows[1][4]
    by = {(r[0], r[1]): r for r in rows}
    w_v = sum(by[(t, "rprr")][-1] for t in STUDY_TRAJECTORIES)
    w_s = sum(by[(t, "rrpr")][-1] for t in STUDY_TRAJECTORIES)
    peak1 = {n: max(by[(t, n)][2] for t in STUDY_TRAJECTORIES) for n in ROBOTS}
    m11 = {r[0]: r[2] for r in ws.rows}
    m11_min = {r[0]: r[1] for r in ws.rows}
    paths_v = sum(by[(t, "rprr")][2] > by[(t, "rrpr")][2] for t in STUDY_TRAJECTORIES)
    return Comparison(g_v, g_s, w_v, w_s, peak1, m11, m11_min, int(paths_v), planar_max)


def words(ctx, sec: Section, c: Comparison) -> None:
    """The section's finding and its words, from :func:`comparison`."""
    g_v, g_s, w_v, w_s = c.g_v, c.g_s, c.w_v, c.w_s
    peak1, m11, m11_min, paths_v, planar_max = c.peak1, c.m11, c.m11_min, c.paths_v, \
        c.planar_max

    def more(a, b):
        return "more" if a > b else "less"

    ctx.finding(f"The variant's slider lifts {g_v / 9.81:.0f} kg ({g_v:.1f} N), twice the "
                f"standard SCARA's {g_s / 9.81:.0f} kg. Its planar inertia has a lower "
                f"maximum (M11 up to {m11['rprr']:.3f} against {m11['rrpr']:.3f} kg m^2) but "
                f"a higher minimum ({m11_min['rprr']:.3f} against {m11_min['rrpr']:.3f} "
                f"kg m^2), and it needs the larger joint-1 torque peak on {paths_v} of "
                f"{len(STUDY_TRAJECTORIES)} study paths; along them it needs {w_v:.0f} J of "
                f"|work| against {w_s:.0f} J.")
    sec.add(Text(
        "In words. The two robots share the planar kinematics: the same singular set "
        "(elbow = 0, +-pi), the same determinant L1 L3 |sin(elbow)| and identical "
        "manipulability maps. They differ in what each actuator carries. The variant's "
        f"slider lifts slider, forearm and tool, a constant {g_v:.1f} N, against {g_s:.1f} N "
        "for the standard SCARA, whose slider lifts only itself and the tool; in both, the "
        "prismatic joint is dynamically decoupled (a lone constant diagonal entry of M, a "
        "zero row and column of C). In the plane, the standard SCARA carries the slider at "
        "the forearm tip, the variant at the elbow: the largest M11 over the workspace is "
        f"{m11['rrpr']:.3f} kg m^2 for rrpr against {m11['rprr']:.3f} for rprr, but the "
        f"smallest is {m11_min['rrpr']:.3f} against {m11_min['rprr']:.3f} (the variant "
        "always carries the slider's mass at the elbow), and the "
        f"revolute block's largest eigenvalue {planar_max['rrpr']:.3f} against "
        f"{planar_max['rprr']:.3f}. Along the study trajectories the largest joint-1 torque "
        f"is {peak1['rprr']:.2f} N m for the variant and {peak1['rrpr']:.2f} N m for the "
        f"standard SCARA, and the variant needs {more(w_v, w_s)} mechanical work in total "
        f"({w_v:.1f} J against {w_s:.1f} J, dominated by lifting the heavier vertical load). "
        "The thesis's remark that the variant's equations have fewer terms, and so that it "
        "is easier to control, holds only for the printed (erroneous) forms: the corrected "
        "closed forms have the same structure for both robots, with the masses moved."))
