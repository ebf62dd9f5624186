"""Conclusions: variant or standard, for what; which controller, at what cost (from the tables)."""

from __future__ import annotations

import numpy as np

from scara_pin.controllers import CONTROLLERS
from scara_pin.output.document import Section, Text


def build(ctx) -> Section:
    sec = Section("conclusions", "9. Conclusions")
    fair = ctx.shared.get("fair")
    digital = ctx.shared.get("digital")
    if fair is None or digital is None:
        sec.add(Text("The conclusions read the tables of sections 7 and 8; build the whole "
                     "report (`scara-pin report`) to see them."))
        return sec
    by, trajs = fair["rows"], fair["trajs"]
    n = len(trajs)

    def mean(robot, c, col):
        return float(np.mean([by[(robot, t, c)][col] for t in trajs]))

    # 1. variant or standard, for what?
    better = fair["better"]
    e_v, e_s = fair["energy"]
    s_v, s_s = fair["slider"]
    pay = {(r[0], r[1]): r[4] for r in fair["payload"]}
    pay_worse = [c for c in CONTROLLERS if abs(pay[("rprr", c)]) > abs(pay[("rrpr", c)])]
    wins = sum(better.values())
    total = n * len(CONTROLLERS)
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
        f"the variant tracks better on {wins} of {n * len(CONTROLLERS)} path-controller "
        f"pairs (table fair_tracking, figure fair_tracking): "
        + ", ".join(f"{better[c]}/{n} under {c}" for c in CONTROLLERS) + ". "
        f"On the vertical axis its slider lifts twice the mass and needs up "
        f"to {s_v:.0f} N against {s_s:.0f} N, and it delivers {e_v:.0f} J against "
        f"{e_s:.0f} J over the same runs (table fair_tracking, energy). Its planar inertia "
        "has a lower maximum but a higher minimum (table workspace). A payload moves its RMS "
        f"task error more than the standard SCARA's under {len(pay_worse)} of "
        f"{len(CONTROLLERS)} controllers (table fair_payload). " + verdict]
    # 2. which controller, at what cost?
    rank = {r: sorted(CONTROLLERS, key=lambda c, r=r: mean(r, c, 3)) for r in ("rprr", "rrpr")}
    cost = {r: {c: (mean(r, c, 3), mean(r, c, 10), max(by[(r, t, c)][5] for t in trajs))
                for c in CONTROLLERS} for r in ("rprr", "rrpr")}

    def show(r):
        return "; ".join(f"{c} {cost[r][c][0]:.2e} m, {cost[r][c][1]:.1f} J, base peak "
                         f"{cost[r][c][2]:.1f} N m" for c in rank[r])

    best_dig = digital["best"]
    dig = "; ".join(f"{rb} at {rate:g} Hz: {b[2]} ({b[4]:.2e} m)"
                    for (rb, rate), b in best_dig.items() if b is not None)
    lines.append(
        "Which controller, at what cost? Ranked by mean RMS task error, with the energy and "
        f"the base joint's peak torque (table fair_tracking): variant: {show('rprr')}. "
        f"Standard: {show('rrpr')}. The model-based baselines, which the study did not "
        "test, are the references a sliding-mode design has to beat: the study's PD "
        "carries no gravity term, so most of its slider error is sag (section 4). Under "
        f"a digital controller (table digital) the best per robot and rate are: {dig}; "
        "the study's gains run on none of them (table sampled_data).")
    if fair["marks"]:
        changes = ", ".join(f"{c} by up to {100 * v:.1f} %"
                            for c, v in fair["max_change"].items())
        same = fair["better_fine"] == fair["better"]
        lines.append(f"{fair['marks']} values of table fair_tracking are marked as not "
                     f"converged (sign friction sticking near zero velocity): {changes} "
                     "between dt and dt/4. The numbers quoted above are at dt; the verdict "
                     "(which robot tracks better on each path and controller) is "
                     + ("the same at dt/4." if same else "different at dt/4: "
                        + ", ".join(f"{fair['better_fine'][c]}/{n} under {c}"
                                    for c in CONTROLLERS) + "."))
    for line in lines:
        sec.add(Text(line))
    ctx.finding(verdict.replace("So, on", "On") + " (section 9)")
    return sec
