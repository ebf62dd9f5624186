"""The study's experiment, reproduced: variant, 3 controllers x 4 trajectories, published setup."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scara_pin.core.document import Section, Table, Text
from scara_pin.dynamics.friction import Friction
from scara_pin.metrics.tracking import joint_error
from scara_pin.report.study_runs import HELD_REASON, horizon, matrix_tables, specs, trajectories
from scara_pin.sim.figures import plot_runs
from scara_pin.sim.options import DEFAULT_DT, PUBLISHED_SAMPLE_DT
from scara_pin.sim.spec import RunSpec
from scara_pin.study import published
from scara_pin.study import reproduction as R


def step_study(ctx, sec: Section) -> dict:
    """Why published-convention torques change with the step: a step study at h/2, h/4
    and h/16 (h the held reference's spacing), with a smooth friction sign, and the
    physical conventions for contrast. Returns the figures the text quotes."""
    h = PUBLISHED_SAMPLE_DT
    sub = Section("study-steps", "4.1 Why some published-convention numbers depend on the step")
    t_end = horizon(ctx)
    base = RunSpec("rprr", "linear-1", "pd-smc", "published", t_end=t_end)
    cases = [("published, dt = h/2", base.replace(dt=h / 2)),
             ("published, dt = h/4 (default)", base.replace(dt=h / 4)),
             ("published, dt = h/16", base.replace(dt=h / 16)),
             ("published, dt = 0.5 ms (does not divide h)", base.replace(dt=5e-4)),
             ("published with tanh sign (eps 0.01 rad/s), dt = h/2",
              base.replace(dt=h / 2, friction=Friction("published", smooth_eps=0.01))),
             ("published with tanh sign (eps 0.01 rad/s), dt = h/16",
              base.replace(dt=h / 16, friction=Friction("published", smooth_eps=0.01))),
             ("analytic reference, published friction, dt = 0.5 ms",
              base.replace(dt=5e-4, reference="analytic")),
             ("analytic reference, published friction, dt = 0.125 ms",
              base.replace(dt=1.25e-4, reference="analytic")),
             ("physical conventions, dt = 0.5 ms", base.replace(conventions="physical",
                                                                 dt=5e-4)),
             ("physical conventions, dt = 0.125 ms", base.replace(conventions="physical",
                                                                   dt=1.25e-4))]
    runs = ctx.runs([c for _, c in cases])
    rows = []
    for (label, _), r in zip(cases, runs, strict=True):
        u4 = r.u[:, 3]
        crossings = int(np.count_nonzero(np.diff(np.sign(r.dq[:, 3])) != 0))
        rows.append([label, float(u4.mean()), float(np.abs(u4).max()),
                     float(joint_error(r)["mean"][1]), float(np.abs(r.dq[:, 3]).min()),
                     crossings])
    cols = ["run", "mean u4 [N m]", "peak |u4| [N m]", "mean e2 [m]", "min |dq4| [rad/s]",
            "sign changes of dq4"]
    sub.add(ctx.table("study_step_study", cols, rows,
                      "variant, linear-1, PD-SMC, published setup unless stated; "
                      "h = 2/1999 s is the held reference's sample spacing", fmt="{:.4g}",
                      units=[None, "N m", "N m", "m", "rad/s", None]))
    figures = {label: row for (label, _), row in zip(cases, rows, strict=True)}
    half, quarter, sixteenth = (figures[k] for k in (
        "published, dt = h/2", "published, dt = h/4 (default)", "published, dt = h/16"))
    tanh_half, tanh_fine = (figures[k] for k in (
        "published with tanh sign (eps 0.01 rad/s), dt = h/2",
        "published with tanh sign (eps 0.01 rad/s), dt = h/16"))
    ana_a, ana_b = (figures[k] for k in ("analytic reference, published friction, dt = 0.5 ms",
                                         "analytic reference, published friction, "
                                         "dt = 0.125 ms"))
    sub.add(Text(
        "A first guess was that the published friction sign, whose Coulomb jump at dq = 0 "
        "pushes along the velocity, makes the solution non-unique near zero velocity. The "
        f"table refutes it: joint 4 changes direction {half[5]} times (it starts from rest "
        "and turns one way), so its friction jump is met only at the start. A smooth tanh "
        f"sign gives the same numbers (mean u4 {tanh_half[1]:.3g} N m at h/2 and "
        f"{tanh_fine[1]:.3g} N m at h/16, as with sign()). What does converge is the same "
        f"friction with the analytic (smooth) reference: mean u4 {ana_a[1]:.4g} and "
        f"{ana_b[1]:.4g} N m at 0.5 and 0.125 ms. The cause is the held reference: it jumps "
        "every sample, each jump kicks joint 4's fast mode (Izz 2e-4 kg m^2, Kd 1225 N m s, "
        "a pole near -6e6 1/s), and one L-stable step per jump damps the kick wrongly. With "
        f"a step of h/2 the mean u4 is {half[1]:.4g} N m; at h/4 it is {quarter[1]:.4g} and "
        f"at h/16 {sixteenth[1]:.4g} N m, and a step that does not divide h (0.5 ms) puts "
        "the jumps inside steps. Hence the default step of the published setup is h/4, "
        "every table below is checked against h/16, and `simulate` warns about a step "
        "that does not divide h or gives fewer than 4 steps per sample. Tracking errors "
        f"hardly depend on this (mean e2 {half[3]:.5g} m at h/2, {sixteenth[3]:.5g} m at "
        "h/16); the torques of joint 4 and near-zero means do."))
    sec.subsections.append(sub)
    return {"u4_half": half[1], "u4_quarter": quarter[1], "u4_sixteenth": sixteenth[1]}


@dataclass(frozen=True)
class Reproduction:
    """What section 4.2 found: the figures by cause, whether the circle tables read
    better exchanged (hypothesis 1), and table reproduction_apd_smc_slider (hypothesis 2)."""

    score: dict
    swap: bool
    h2: Table


def published_against_ours(ctx, sec: Section) -> Reproduction:
    """4.2: every figure of Tables 5.4-5.16 beside ours, with its computed cause, the two
    hypotheses tested, and the score. Whole in a quick report too (all four paths)."""
    sub = Section("study-reproduction", "4.2 The study's tables beside ours")
    runs, fine, printed, exchanged = _reproduced(ctx)
    swap = _circles(exchanged) > _circles(printed)
    rows = exchanged if swap else printed
    score, kinds = _reproduction_tables(ctx, sub, rows, swap)
    h2_table = _hypothesis_2(ctx, sub, runs, fine, swap)
    sub.add(Text(_reproduction_words(rows, runs, printed, exchanged, swap, score, kinds,
                                     h2_table.rows)))
    sec.subsections.append(sub)
    return Reproduction(score, swap, h2_table)


def _circles(rows) -> int:
    """The circle tables' figures reproduced among ``rows``."""
    return sum(r.cause == R.CAUSES[0] for r in rows if r.figure.table in CIRCLE_TABLES)


def _reproduced(ctx):
    """The published runs (at dt, at dt/4) by (path, controller), and every published
    figure against them (:func:`scara_pin.study.reproduction.reproduction`) as printed
    and with the circles exchanged."""
    base = [RunSpec("rprr", t, c, "published") for t in published.TRAJECTORIES
            for c in published.CONTROLLERS]
    runs, fine = ctx.checked_runs(base)
    cf = ctx.runs([s.replace(plant="rprr-code") for s in base])

    def by_key(results):
        return {(r.info.trajectory, r.info.controller): r for r in results}

    runs, fine, cf = by_key(runs), by_key(fine), by_key(cf)
    printed = R.reproduction(runs, fine, cf)
    exchanged = R.reproduction(runs, fine, cf, exchange_circles=True)
    return runs, fine, printed, exchanged


def _reproduction_tables(ctx, sub: Section, rows, swap: bool) -> tuple[dict, dict]:
    """Tables reproduction and its scores (by cause, by table, by joint); returns the
    counts by cause, overall and by kind of figure."""
    sub.add(ctx.table("reproduction", [
        "table", "printed for", "our run", "controller", "figure", "unit", "published",
        "ours", "ours at dt/4", "rel_diff", "cause", "evidence"],
        [[r.figure.table, printed_for(r.figure, swap), r.figure.trajectory,
          r.figure.controller, r.figure.label, r.figure.unit, r.figure.value, r.ours,
          r.ours_fine, r.rel_diff, r.cause, r.detail] for r in rows],
        "every figure of Tables 5.4-5.16 against ours (variant, published conventions, "
        f"default step; 'ours at dt/4' beside it); rel_diff = (ours - published) / "
        f"|published|; a figure within {100 * R.TOLERANCE:g} % is reproduced; the cause is "
        "the first of the fixed set that a computation supports (scara_pin.study.reproduction)"
        + ("; the circle tables are read with circle I and II exchanged (hypothesis 1)"
           if swap else ""), fmt="{:.4g}",
        units=[None, None, None, None, None, None, None, None, None, "1", None, None]))
    score = R.counts(rows)
    kinds = {k: R.counts([r for r in rows if r.figure.kind == k])
             for k in ("joint error", "torque", "task error")}
    sub.add(ctx.table("reproduction_score", ["cause", "figures", "joint errors", "torques",
                                             "task errors"],
                      [[c, score[c], *(kinds[k][c] for k in kinds)] for c in R.CAUSES],
                      f"the {len(rows)} published figures by cause (the regression guard of "
                      "the tests holds the count reproduced)", fmt="{:g}"))
    per_table = R.counts(rows, by="table")
    sub.add(ctx.table("reproduction_by_table", ["table", *R.CAUSES],
                      [[t, *(n[c] for c in R.CAUSES)] for t, n in per_table.items()],
                      "figures per cause, by table", fmt="{:g}"))
    per_joint = R.counts(rows, by="joint")
    sub.add(ctx.table("reproduction_by_joint", ["joint or axis", *R.CAUSES],
                      [[j, *(n[c] for c in R.CAUSES)] for j, n in per_joint.items()],
                      "figures per cause, by joint (1-4) or task axis (x, y, z)", fmt="{:g}"))
    return score, kinds


def _hypothesis_2(ctx, sub: Section, runs: dict, fine: dict, swap: bool) -> Table:
    """Table reproduction_apd_smc_slider: which signal of APD-SMC's slider the published
    maximum is."""
    def slider_rows(by):
        out = []
        for t in published.TRAJECTORIES:
            run = by[(R.CIRCLES_EXCHANGED.get(t, t) if swap else t, "apd-smc")]
            u, tau_hat, f = run.u[:, 1], run.tau_hat[:, 1], run.friction[:, 1]
            out.append([t, run.info.trajectory, published.TORQUES[t]["apd-smc"][1],
                        float(u.max()), float((u - tau_hat).max()), float(tau_hat.max()),
                        float(f.max())])
        return out

    h2_table = sub.add(ctx.table("reproduction_apd_smc_slider", [
        "printed for", "our run", "published max u2 [N]", "max u2 [N]",
        "max (u2 - tau_hat2) [N]", "max tau_hat2 [N]", "max friction f2 [N]"],
        slider_rows(runs),
        "hypothesis 2: which signal of APD-SMC's slider the published maximum is",
        fmt="{:.4g}", units=[None, None, "N", "N", "N", "N", "N"], fine=slider_rows(fine)))
    return h2_table


def _reproduction_words(rows, runs: dict, printed, exchanged, swap: bool, score: dict,
                        kinds: dict, h2: list) -> str:
    """Section 4.2's words: the score, and each hypothesis tested (``h2``: the rows of
    table reproduction_apd_smc_slider, at dt/4)."""
    u2_printed = sorted(published.TORQUES[t]["apd-smc"][1] for t in published.TRAJECTORIES)
    printed_range = f"{u2_printed[0]:.0f}-{u2_printed[-1]:.0f}"
    worst = max(abs(r[4] - r[2]) / r[2] for r in h2)
    worst_u = max(abs(r[3] - r[2]) / r[2] for r in h2)
    apd_13 = [r for r in rows if r.figure.controller == "apd-smc" and r.figure.kind == "torque"
              and r.figure.index in (1, 3) and r.figure.trajectory.startswith("linear")]
    minus = [(r, R.signals(r.figure, runs[(r.figure.trajectory, "apd-smc")])["max of u - tau_hat"])
             for r in apd_13]
    return (
        f"Score: {score[R.CAUSES[0]]} of {len(rows)} figures are reproduced within "
        f"{100 * R.TOLERANCE:g} % ("
        + ", ".join(f"{kinds[k][R.CAUSES[0]]} of {sum(kinds[k].values())} {k}s" for k in kinds)
        + "); " + ", ".join(f"{score[c]} {c}" for c in R.CAUSES[1:]) + " (table "
        "reproduction_score; by table and by joint beside it). Hypothesis 1, the circle "
        f"tables exchanged: read as printed, {_circles(printed)} of the circle tables' "
        f"figures are reproduced; with circle I and II exchanged, {_circles(exchanged)}. "
        + ("The hypothesis holds: the table above uses the exchanged reading (the slider's "
           "peak force, which grows with the radius, is larger in the tables printed for "
           "circle II, whose radius Table 5.10 gives as the smaller). " if swap else
           "The hypothesis fails: the table keeps the printed reading. ")
        + "Other readings of the garbled Eq. 5.3 were not tried. Hypothesis 2, APD-SMC's "
        f"slider maximum of {printed_range} N on every path: the maximum of u2 - tau_hat2 (the "
        f"control without its adaptive term) is within {100 * worst:.1f} % of the published "
        f"figure on all four paths, where our u2 differs by up to {100 * worst_u:.0f} % "
        "(table reproduction_apd_smc_slider); "
        + ("the hypothesis holds for the slider. " if worst <= R.TOLERANCE else
           "the hypothesis fails. ")
        + "On the linear paths APD-SMC's joint 1 and 3 maxima read "
        + "; ".join(f"{r.figure.value:g} published, {r.ours:.3g} ours, {m:.3g} for u - tau_hat"
                    f" ({r.figure.trajectory}, joint {r.figure.index})" for r, m in minus)
        + ". The study's appendix overwrites torque.td3 with the friction in the APD-SMC "
        "function; the friction column above rules that signal out for the slider.")


def printed_for(fig, swap: bool) -> str:
    """The trajectory a figure's table is printed for (before any exchange)."""
    return R.CIRCLES_EXCHANGED.get(fig.trajectory, fig.trajectory) if swap else fig.trajectory


#: The tables printed for the circles.
CIRCLE_TABLES = {t for c in ("circle-1", "circle-2") for t in published.TABLE_NUMBERS[c]}


def build(ctx) -> Section:
    sec = Section("study", "4. The study's experiment, reproduced")
    dt = DEFAULT_DT["published"]
    sec.add(Text(_intro(dt)))
    steps = step_study(ctx, sec)
    repro = published_against_ours(ctx, sec)
    runs, marks = study_matrix(ctx, sec)
    observations(ctx, sec, runs, repro, steps, marks, dt)
    return sec


def _intro(dt: float) -> str:
    """The section's opening paragraph: the published conventions, one by one."""
    return (
        "Conventions `published`: the variant (rprr) with the appendix code's parameters, "
        "friction with the published sign (Eq. 4.11, factor 2: its Coulomb/Stribeck part "
        "pushes along the velocity), the published reference (2000 samples on [0, 2] s, "
        "forward differences, sample j = int32(t/dt + 1) held), g = 9.8, start on the "
        "reference with tau_hat(0) = 0, the code's gains (Kp = [1500, 2500, 1250, 750], "
        "Kd = [1050, 1750, 875, 1225], Ks = [100, 75, 50, 50], lambda = 100, phi = 0.2, "
        "sigma = 2000) on every trajectory. The study's PD has no gravity compensation: "
        "its slider sags by about G/Kp = 78.5 N / 2500 N/m = 31 mm at rest. Task errors are "
        "in the code's frame (x = L3 sin(t1 + t3) + L1 sin t1), so their signs match the "
        f"published ones. Integrator: ROS2 (L-stable, 2nd order) at dt = {dt:.6g} s, a "
        "quarter of the reference's sample spacing (section 4.1); errors are taken at the "
        "2000 sample times, like the code's err = Qd - x. Errors are e = q_ref - q; 'max u' "
        "is the signed maximum over time (u(0) = 0, so a joint whose torque stays negative "
        "shows 0, as published), 'peak |u|' beside it. Every number is checked against "
        f"the same run at dt/4 and marked \u2020 where it changes by more than 1 % and more "
        "than its unit's floor (1e-5 rad, 1e-6 m, 0.05 N m).")


def study_matrix(ctx, sec: Section) -> tuple[list, int]:
    """The study's three tables per path and a figure per path; returns the runs (at dt)
    and the number of values marked as not converged."""
    runs, fine = ctx.checked_runs(specs(ctx))
    marks = matrix_tables(ctx, sec, runs, fine, prefix="study", what="published conventions",
                          reason=HELD_REASON)
    for traj in trajectories(ctx):
        group = [r for r in runs if r.info.trajectory == traj]
        sec.add(ctx.figure(f"study_{traj}", lambda fig, g=group, t=traj: plot_runs(
            fig, g, title=f"rprr, {t}, published conventions"),
            f"{traj}: joint errors, control torques, task-space errors and tool paths of "
            "the three controllers (variant, published conventions)", size=(14, 9)))
    return runs, marks


def observations(ctx, sec: Section, runs: list, repro: Reproduction, steps: dict,
                 marks: int, dt: float) -> None:
    """The section's findings and observations, from its runs and tables."""
    apd = {r.info.trajectory: r for r in runs if r.info.controller == "apd-smc"}
    pd = {r.info.trajectory: r for r in runs if r.info.controller == "pd"}
    gap = {t: abs(joint_error(pd[t])["mean"][1]) - abs(joint_error(apd[t])["mean"][1])
           for t in apd}
    ctx.finding(
        f"Reproducing the study's setup, APD-SMC's mean slider error is smaller than PD's "
        f"by {1e3 * min(gap.values()):.1f}-{1e3 * max(gap.values()):.1f} mm on every "
        "trajectory; most of that is PD sagging under the 78.5 N weight of what the slider "
        "lifts, since the study's PD has no gravity compensation (section 7 adds "
        "PD + G(q) and computed torque).")
    ctx.finding(
        f"Against the study's Tables 5.4-5.16, {repro.score[R.CAUSES[0]]} of 216 figures "
        f"are reproduced within {100 * R.TOLERANCE:g} %; every other one has a computed "
        "cause or is marked unexplained (table reproduction)"
        + ("; the circle tables match better read with circle I and II exchanged" if
           repro.swap else "") + ", and APD-SMC's published slider maximum is the "
        "control without its adaptive term, u2 - tau_hat2 (section 4.2).")
    sec.add(Text(
        "Observations. On every trajectory the sliding-mode controllers reduce the slider's "
        f"mean error: APD-SMC's is smaller than PD's by {1e3 * min(gap.values()):.1f} to "
        f"{1e3 * max(gap.values()):.1f} mm. PD's slider error is mostly sag: PD has no "
        "gravity term, and the slider carries 8 kg. Section 4.2 sets every published "
        f"figure beside ours. {marks} values of the tables above are marked as not "
        f"converged at dt = {dt:.4g} s against dt/4; at h/2 (the step a naive port would "
        f"use) joint 4's mean torque would read {steps['u4_half']:.3g} N m instead of "
        f"{steps['u4_sixteenth']:.3g}. Note from the appendix: in the APD-SMC function "
        "torque.td3(j,:) is assigned u and then overwritten with the friction f in the "
        "same call; if the published APD-SMC torques were read from td3, they are "
        "friction torques."))
