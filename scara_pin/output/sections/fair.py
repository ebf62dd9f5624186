"""Variant versus standard with gains designed for each robot by one rule, every
registered controller."""

from __future__ import annotations

import numpy as np

from scara_pin.control import REGISTRY
from scara_pin.controllers import CONTROLLERS, Gains, default_gains
from scara_pin.metrics import (
    MISS_TOLERANCE,
    contour_error,
    missed_joints,
    task_rms,
    torque,
    yaw_error,
)
from scara_pin.model import load_robot
from scara_pin.output import verdicts
from scara_pin.output.document import Section, Text
from scara_pin.output.figures import CONTROLLER_COLORS
from scara_pin.output.verdicts import BASE, ENERGY, MISSED, RMS, SLIDER, YAW
from scara_pin.sim.spec import RunSpec
from scara_pin.trajectory import STUDY_TRAJECTORIES

ROBOTS = ("rprr", "rrpr")
#: The one rule: every joint's poles at this bandwidth and damping (Gains.for_robot).
BANDWIDTH_HZ = 8.0
DAMPING = 1.0
PAYLOADS = (0.0, 2.0)  # [kg] for the sensitivity
FMT = "{:.4g}"


def missed(r) -> str:
    """The joints (1-based) a run leaves behind (:func:`~scara_pin.metrics.missed_joints`),
    or "-"."""
    return ", ".join(map(str, missed_joints(r))) or "-"


def gains(robot_name: str, controller: str) -> Gains:
    """The rule's gains for one robot and controller."""
    return default_gains(load_robot(robot_name), controller, bandwidth_hz=BANDWIDTH_HZ,
                         damping=DAMPING)


def energy(r) -> float:
    """Energy the actuators deliver, the integral of sum_j |u_j dq_j| dt [J]."""
    power = np.abs(r.u * r.dq).sum(axis=1)
    return float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(r.t)))


def roles(r) -> dict[str, int]:
    """Joint index by role: base, slider, elbow, tool (the two robots order them apart)."""
    slider = r.info.joint_units.index("m")
    elbow = 2 if r.info.robot == "rprr" else 1
    return {"base": 0, "elbow": elbow, "slider": slider, "tool": 3}


def trajectories(ctx):
    return ("linear-1", "circle-2") if ctx.quick else tuple(STUDY_TRAJECTORIES)


def build(ctx) -> Section:
    sec = Section("fair", "7. Variant versus standard, with gains designed by one rule")
    t_end = 1.0 if ctx.quick else None
    trajs = trajectories(ctx)
    sec.add(Text(
        "Section 5.2 runs the standard SCARA with the variant's gains, which is unfair: its "
        "slider gets the variant's elbow gains. Here each robot gets gains from one rule, "
        f"`Gains.for_robot(robot, bandwidth_hz={BANDWIDTH_HZ:g}, damping={DAMPING:g})`: each "
        "joint's PD poles at that bandwidth and damping from the joint's largest diagonal "
        "inertia over its range (Kp = I w^2, Kd = 2 zeta I w), and the sliding-mode terms by "
        "the rule its docstring states (lambda = w, phi = 0.2, Ks = phi Kd / 2, sigma = "
        "min Kp / 10). Computed torque gets the same poles as acceleration gains (Kp = w^2, "
        "Kd = 2 zeta w). Physical conventions (dissipative friction, analytic reference, "
        f"g = 9.81), both robots on the same paths under all {len(CONTROLLERS)} controllers ("
        + "; ".join(f"`{c}`: u = {REGISTRY[c].equation}" for c in CONTROLLERS)
        + "). Every number is checked against dt/4."))
    rows = []
    for name in ROBOTS:  # one row per distinct gain set, naming its controllers
        sets: dict[tuple, list[str]] = {}
        for c in CONTROLLERS:
            g = gains(name, c)
            sets.setdefault((*map(float, g.kp), *map(float, g.kd)), []).append(c)
        rows += [[name, ", ".join(cs), *values] for values, cs in sets.items()]
    sec.add(ctx.table("fair_gains", ["robot", "controllers", *(f"Kp{j}" for j in range(1, 5)),
                                     *(f"Kd{j}" for j in range(1, 5))], rows,
                      "the rule's gains, joint order as each robot's q (torque gains in "
                      "N m/rad, N/m, N m s/rad, N s/m; computed torque in 1/s^2 and 1/s)",
                      fmt=FMT))

    specs = [RunSpec(r, t, c, "physical", t_end=t_end, gains=gains(r, c))
             for r in ROBOTS for t in trajs for c in CONTROLLERS]
    runs, fine = ctx.checked_runs(specs)

    def metric_rows(results):
        out = []
        for r in results:
            ro = roles(r)
            pk, rms = torque(r)["peak_abs"], torque(r)["rms"]
            out.append([r.info.robot, r.info.trajectory, r.info.controller, task_rms(r),
                        yaw_error(r)["rms"], contour_error(r)["mean"], float(pk[ro["base"]]),
                        float(pk[ro["elbow"]]), float(pk[ro["slider"]]),
                        float(rms[ro["base"]]), float(rms[ro["slider"]]), energy(r),
                        missed(r)])
        return out

    cols = ["robot", "trajectory", "controller", RMS, YAW, "mean contour [m]", BASE,
            "peak |u| elbow [N m]", SLIDER, "RMS u base [N m]", "RMS u slider [N]", ENERGY,
            MISSED]
    units = [None, None, None, "m", "rad", "m", "N m", "N m", "N", "N m", "N", "J", None]
    rows, fine_rows = metric_rows(runs), metric_rows(fine)
    table = ctx.table("fair_tracking", cols, rows, "both robots, rule gains, physical "
                      "conventions; joints named by role (base, elbow, slider); the tool's "
                      "yaw error is beside the position error, never added to it, and a "
                      f"joint whose max |e| exceeds {MISS_TOLERANCE['rad']:g} rad "
                      f"({MISS_TOLERANCE['m']:g} m) is listed as missing its reference",
                      fmt=FMT,
                      units=units, fine=fine_rows,
                      reason="Cause: sign() friction under the physical conventions sticks "
                      "and slips near zero velocity, which a fixed step resolves differently.")
    sec.add(table)

    # payload sensitivity
    pay_specs = [RunSpec(r, trajs[0], c, "physical", t_end=t_end, gains=gains(r, c),
                         payload=p) for r in ROBOTS for c in CONTROLLERS for p in PAYLOADS]
    pay, pay_fine = ctx.checked_runs(pay_specs)

    def pay_rows(results):
        out = []
        for i in range(0, len(results), len(PAYLOADS)):
            a, b = results[i], results[i + len(PAYLOADS) - 1]
            out.append([a.info.robot, a.info.controller, task_rms(a), task_rms(b),
                        task_rms(b) - task_rms(a),
                        float(torque(b)["peak_abs"][roles(b)["slider"]]
                              - torque(a)["peak_abs"][roles(a)["slider"]])])
        return out

    prow = pay_rows(pay)
    pay_table = sec.add(ctx.table("fair_payload", ["robot", "controller",
                                       f"RMS task error at {PAYLOADS[0]:g} kg [m]",
                                       f"RMS task error at {PAYLOADS[-1]:g} kg [m]",
                                       "change [m]", "change of the slider's peak [N]"],
                      prow, f"payload sensitivity on {trajs[0]}, rule gains (designed "
                      "without the payload)", fmt=FMT,
                      units=[None, None, "m", "m", "m", "N"], fine=pay_rows(pay_fine)))

    def draw(fig):
        axes = fig.subplots(1, 2)
        x = np.arange(len(trajs))
        width = 0.8 / len(CONTROLLERS)
        for ax, name in zip(axes, ROBOTS, strict=True):
            for k, c in enumerate(CONTROLLERS):
                heights = [table.value(RMS, robot=name, trajectory=t, controller=c)
                           for t in trajs]
                ax.bar(x + (k - (len(CONTROLLERS) - 1) / 2) * width, heights, width,
                       label=c, color=CONTROLLER_COLORS[c])
            ax.set_yscale("log")
            ax.set_xticks(x, trajs, fontsize=9)
            ax.set_xlabel("trajectory", fontsize=9)
            ax.set_ylabel("RMS task error [m]", fontsize=9)
            ax.set_title(f"{name}, rule gains", fontsize=10)
            ax.grid(axis="y", alpha=0.3)
        axes[1].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0))
        fig.tight_layout()

    sec.add(ctx.figure("fair_tracking", draw, "RMS task-space error of both robots under the "
                       f"{len(CONTROLLERS)} controllers with the rule's gains (physical "
                       "conventions)",
                       size=(12, 4.5)))

    # what the words say, computed from the table by column name
    v = verdicts.robot_verdict(table, pay_table)
    better = v["better"]
    e_v, e_s = (v["energy"][r] for r in ROBOTS)
    slider_v, slider_s = (v["slider"][r] for r in ROBOTS)
    best = {name: verdicts.controller_costs(table, name)[0][0] for name in ROBOTS}
    summary = {"tracking": table, "payload": pay_table, "trajs": trajs}
    ctx.shared["fair"] = summary
    n = len(trajs)
    sec.add(Text(
        "In words. With gains designed by one rule, the variant tracks better than the "
        "standard SCARA on " + ", ".join(f"{better[c]} of {n} paths under {c}"
                                         for c in CONTROLLERS)
        + f". Its slider's force peaks at {slider_v:.1f} N against {slider_s:.1f} N (it "
        f"lifts twice the mass), and over all runs it delivers {e_v:.1f} J against "
        f"{e_s:.1f} J. The best controller by mean RMS task error is {best['rprr']} on the "
        f"variant and {best['rrpr']} on the standard SCARA."))
    ctx.finding(
        f"With gains designed by one rule for each robot ({BANDWIDTH_HZ:g} Hz, zeta "
        f"{DAMPING:g}), the variant tracks better than the standard SCARA on "
        f"{sum(better.values())} of {n * len(CONTROLLERS)} path-controller pairs, needs "
        f"{slider_v:.0f} N of slider force against {slider_s:.0f} N, and draws {e_v:.0f} J "
        f"against {e_s:.0f} J over the runs (section 7).")
    return sec
