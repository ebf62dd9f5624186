"""Conclusions: variant or standard, for what; which controller, at what cost (from the
tables of sections 7 and 8, read by column name through :mod:`scara_pin.output.verdicts`)."""

from __future__ import annotations

from scara_pin.output import verdicts
from scara_pin.output.document import Section, Text
from scara_pin.output.verdicts import RATE, RMS, STANDARD, VARIANT


def build(ctx) -> Section:
    sec = Section("conclusions", "9. Conclusions")
    fair = ctx.shared.get("fair")
    digital = ctx.shared.get("digital")
    if fair is None or digital is None:
        sec.add(Text("The conclusions read the tables of sections 7 and 8; build the whole "
                     "report (`scara-pin report`) to see them."))
        return sec
    tracking, trajs = fair["tracking"], fair["trajs"]
    n = len(trajs)
    v = verdicts.robot_verdict(tracking, fair["payload"])
    better, wins, total = v["better"], v["wins"], v["total"]
    e_v, e_s = v["energy"][VARIANT], v["energy"][STANDARD]
    s_v, s_s = v["slider"][VARIANT], v["slider"][STANDARD]
    ws = ctx.shared.get("workspace", {})
    m11 = ws.get("m11_max", {})
    inertia = (f" The variant's one structural advantage is the lower maximum planar inertia "
               f"(M11 up to {m11['rprr']:.3f} against {m11['rrpr']:.3f} kg m^2), which "
               "these paths do not turn into better tracking." if m11 else "")
    if wins < total / 2:
        verdict = (f"So, on these paths and with these gains, the standard SCARA is the "
                   f"better robot: it tracks better in {total - wins} of {total} pairs with "
                   f"less slider force ({s_s:.0f} against {s_v:.0f} N) and less energy."
                   + inertia + " The variant would pay off only where planar inertia, not "
                   "the vertical load, limits the task.")
    else:
        verdict = (f"So, on these paths and with these gains, the variant is the better "
                   f"tracker ({wins} of {total} pairs), at the cost of {s_v - s_s:.0f} N "
                   f"more slider force and {e_v - e_s:.0f} J more energy; the standard SCARA "
                   "keeps the edge where the vertical load or the energy matter.")
    lines = [
        f"Variant or standard, for what? With gains designed by one rule (table fair_gains), "
        f"the variant tracks better on {wins} of {total} path-controller "
        f"pairs (table fair_tracking, figure fair_tracking): "
        + ", ".join(f"{k}/{n} under {c}" for c, k in better.items()) + ". "
        f"On the vertical axis its slider lifts twice the mass and needs up "
        f"to {s_v:.0f} N against {s_s:.0f} N, and it delivers {e_v:.0f} J against "
        f"{e_s:.0f} J over the same runs (table fair_tracking, energy). Its planar inertia "
        "has a lower maximum but a higher minimum (table workspace). A payload moves its RMS "
        f"task error more than the standard SCARA's under {len(v['payload_worse'])} of "
        f"{len(better)} controllers (table fair_payload). " + verdict]

    # 2. which controller, at what cost?
    def show(robot):
        return "; ".join(f"{c} {rms:.2e} m, {e:.1f} J, base peak {base:.1f} N m"
                         for c, rms, e, base in verdicts.controller_costs(tracking, robot))

    table = digital["table"]
    bests = []
    for robot in dict.fromkeys(table.column("robot")):
        for rate in dict.fromkeys(table.column(RATE, robot=robot)):
            b = verdicts.best(table, RMS, robot=robot, status="ok", **{RATE: rate})
            if b is not None:
                bests.append(f"{robot} at {rate:g} Hz: {b['controller']} ({b[RMS]:.2e} m)")
    lines.append(
        "Which controller, at what cost? Ranked by mean RMS task error, with the energy and "
        f"the base joint's peak torque (table fair_tracking): variant: {show(VARIANT)}. "
        f"Standard: {show(STANDARD)}. The model-based baselines, which the study did not "
        "test, are the references a sliding-mode design has to beat: the study's PD "
        "carries no gravity term, so most of its slider error is sag (section 4). Under "
        f"a digital controller (table digital) the best per robot and rate are: "
        f"{'; '.join(bests)}; the study's gains run on none of them (table sampled_data).")
    if tracking.marks:
        changes = ", ".join(f"{c} by up to {100 * x:.1f} %"
                            for c, x in tracking.largest_changes().items())
        fine = verdicts.robot_verdict(tracking, fair["payload"], fine=True)["better"]
        lines.append(f"{len(tracking.marks)} values of table fair_tracking are marked as not "
                     f"converged (sign friction sticking near zero velocity): {changes} "
                     "between dt and dt/4. The numbers quoted above are at dt; the verdict "
                     "(which robot tracks better on each path and controller) is "
                     + ("the same at dt/4." if fine == better else "different at dt/4: "
                        + ", ".join(f"{k}/{n} under {c}" for c, k in fine.items()) + "."))
    for line in lines:
        sec.add(Text(line))
    ctx.finding(verdict.replace("So, on", "On") + " (section 9)")
    return sec
