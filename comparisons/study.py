"""The study's experiment, reproduced: variant, 3 controllers x 4 trajectories, published setup."""

from __future__ import annotations

import numpy as np

from scara_pin.experiments import (
    CONTROLLER_ORDER,
    joint_error_rows,
    task_error_rows,
    torque_rows,
)
from scara_pin.output.figures import plot_runs
from scara_pin.report import Section, Text, section_main
from scara_pin.sim.spec import DEFAULT_DT, RunSpec
from scara_pin.trajectory import STUDY_TRAJECTORIES

FMT = "{:.3e}"


def trajectories(ctx) -> tuple[str, ...]:
    return ("linear-1", "circle-2") if ctx.quick else tuple(STUDY_TRAJECTORIES)


def horizon(ctx) -> float | None:
    return 1.0 if ctx.quick else None


def specs(ctx, robot="rprr", conventions="published", **kw) -> list[RunSpec]:
    return [RunSpec(robot, t, c, conventions, t_end=horizon(ctx), **kw)
            for t in trajectories(ctx) for c in CONTROLLER_ORDER]


def matrix_tables(ctx, sec: Section, results, *, prefix: str, what: str) -> None:
    """The study's three tables per trajectory (joint errors, torques, task errors)."""
    by_traj: dict[str, list] = {}
    for r in results:
        by_traj.setdefault(r.info.trajectory, []).append(r)
    for traj, runs in by_traj.items():
        s = runs[0].info
        setup = (f"{what}; {s.robot}, {traj}; friction {s.friction}, reference "
                 f"{s.reference}, g = {s.gravity}; {s.integrator}, dt = "
                 f"{s.dt:.4g} s, t_end = {runs[0].t[-1]:.3g} s")
        sub = Section(f"{prefix}-{traj}", f"{traj}")
        for kind, fn, unit in (("joint_errors", joint_error_rows, "[rad; m for the slider]"),
                               ("torques", torque_rows, "[N m; N for the slider]"),
                               ("task_errors", task_error_rows,
                                f"[m, {s.task_frame} frame]")):
            cols, rows = fn(runs)
            sub.add(ctx.table(f"{prefix}_{traj}_{kind}".replace("-", "_"), cols, rows,
                              f"{kind.replace('_', ' ')} {unit}: {setup}", fmt=FMT))
        sec.subsections.append(sub)


def build(ctx) -> Section:
    sec = Section("study", "4. The study's experiment, reproduced")
    dt = DEFAULT_DT["published"]
    sec.add(Text(
        "Conventions `published`: the variant (rprr) with the appendix code's parameters, "
        "friction with the published sign (Eq. 4.11, factor 2: its Coulomb/Stribeck part "
        "pushes along the velocity), the published reference (2000 samples on [0, 2] s, "
        "forward differences, sample j = int32(t/dt + 1) held), g = 9.8, start on the "
        "reference with tau_hat(0) = 0, the code's gains (Kp = [1500, 2500, 1250, 750], "
        "Kd = [1050, 1750, 875, 1225], Ks = [100, 75, 50, 50], lambda = 100, phi = 0.2, "
        "sigma = 2000) on every trajectory. Task errors are in the code's frame "
        "(x = L3 sin(t1 + t3) + L1 sin t1), so their signs match the published ones. "
        f"Integrator: ROS2 (L-stable, 2nd order) at dt = {dt:.6g} s, half the reference's "
        "sample spacing, so that the held reference's jumps fall on step boundaries; the "
        "errors are taken at the 2000 sample times, like the code's err = Qd - x. Errors are "
        "e = qd - q; 'max u' is the signed maximum over time (u(0) = 0, so a joint whose "
        "torque stays negative shows 0, as published), 'peak |u|' beside it."))
    runs = ctx.runs(specs(ctx))
    matrix_tables(ctx, sec, runs, prefix="study", what="published conventions")

    # a tighter reference run
    factor = 2 if ctx.quick else 4
    tight = ctx.runs(specs(ctx, dt=dt / factor))
    rows = []

    def rel(x, y):  # relative to the larger of |y| and 1 % of the row's scale
        x, y = np.array(x), np.array(y)
        return float(np.max(np.abs(x - y) / np.maximum(np.abs(y), 0.01 * np.abs(y).max())))

    for a, b in zip(runs, tight, strict=True):
        ja, jb = joint_error_rows([a])[1][0][1:], joint_error_rows([b])[1][0][1:]
        ta, tb = torque_rows([a])[1][0][1:], torque_rows([b])[1][0][1:]
        rows.append([a.info.trajectory, a.info.controller,
                     rel(ja[:4], jb[:4]), rel(ja[4:], jb[4:]),
                     float(np.max(np.abs(np.subtract(ta[:4], tb[:4])))),
                     float(np.max(np.abs(np.subtract(ta[4:], tb[4:])))),
                     abs(ja[1] - jb[1]) / abs(jb[1])])
    sec.add(ctx.table("study_step_check", ["trajectory", "controller", "mean e (max rel)",
                                           "SD e (max rel)", "max u (max abs diff) [N m]",
                                           "peak |u| (max abs diff) [N m]", "mean e2 (rel)"],
                      rows, f"difference of the table entries between dt = {dt:.4g} s and a "
                      f"tighter run at dt/{factor} (the tighter run as reference; relative "
                      "differences are floored at 1 % of the largest entry of the row)",
                      fmt="{:.2e}"))
    worst = max(r[6] for r in rows)
    sec.add(Text(
        f"Against the run at dt/{factor}, joint 2's mean error (the largest one) changes by "
        f"at most {100 * worst:.2f} %. Entries that are near zero, and the signed maxima of "
        "the torques, are more sensitive: the held reference jumps every millisecond, and the "
        "stiff loop answers each jump with a short torque transient whose sampled peak depends "
        "on the step. The appendix code's ode15s (rtol 1e-5, atol 1e-3) had the same "
        "sensitivity."))
    for traj in trajectories(ctx):
        group = [r for r in runs if r.info.trajectory == traj]
        sec.add(ctx.figure(f"study_{traj}", lambda fig, g=group, t=traj: plot_runs(
            fig, g, title=f"rprr, {t}, published conventions"),
            f"{traj}: joint errors, control torques, task-space errors and tool paths of "
            "the three controllers (variant, published conventions)", size=(13, 8)))
    apd = [r for r in runs if r.info.controller == "apd-smc"]
    pd = [r for r in runs if r.info.controller == "pd"]
    ratio = [abs(joint_error_rows([a])[1][0][2]) / abs(joint_error_rows([b])[1][0][2])
             for a, b in zip(apd, pd, strict=True)]
    ctx.finding(f"Reproducing the study's setup, the sliding-mode controllers beat PD by far "
                f"on the vertical joint: APD-SMC's joint-2 mean error is {min(ratio):.3f}-"
                f"{max(ratio):.3f} times PD's on every trajectory (the result tables of the "
                "thesis are withheld, so this is a reproduction of its setup, not a match).")
    sec.add(Text(
        "Observations. On every trajectory the sliding-mode controllers reduce the joint-2 "
        f"(vertical) mean error far below PD's: APD-SMC's is {min(ratio):.3f} to "
        f"{max(ratio):.3f} times PD's. The study's tables are withheld from this copy of the "
        "thesis, so these numbers are a reproduction of its setup, not a match to its values. "
        "Note from the appendix: in the APD-SMC function torque.td3(j,:) is assigned u and "
        "then overwritten with the friction f in the same call; if the published APD-SMC "
        "torques were read from td3, they are friction torques."))
    return sec


if __name__ == "__main__":
    raise SystemExit(section_main("study"))
