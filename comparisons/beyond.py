"""Beyond the study: physical conventions, the standard SCARA, contour error, chattering,
the adaptive estimate, the published closed-form plant, and animations."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from scara_pin.experiments import CONTROLLER_ORDER, extra_rows
from scara_pin.friction import Friction
from scara_pin.metrics import joint_error, torque
from scara_pin.model import load_robot
from scara_pin.output.figures import CONTROLLER_COLORS
from scara_pin.report import Link, Section, Text, section_main
from scara_pin.trajectory import make_reference


def _study():
    """The study section's helpers (comparisons/study.py), loaded by path."""
    path = Path(__file__).with_name("study.py")
    spec = importlib.util.spec_from_file_location("scara_pin_comparisons_study", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _compare_rows(left, right, left_name, right_name):
    rows = []
    for a, b in zip(left, right, strict=True):
        ja, jb = joint_error(a), joint_error(b)
        rows.append([a.info.trajectory, a.info.controller,
                     ja["mean"][1], jb["mean"][1], float(np.abs(ja["sd"]).max()),
                     float(np.abs(jb["sd"]).max()), float(torque(a)["peak_abs"].max()),
                     float(torque(b)["peak_abs"].max())])
    cols = ["trajectory", "controller", f"mean e2 {left_name}", f"mean e2 {right_name}",
            f"max SD e {left_name}", f"max SD e {right_name}", f"peak |u| {left_name}",
            f"peak |u| {right_name}"]
    return cols, rows


def build(ctx) -> Section:
    study = _study()
    sec = Section("beyond", "5. Beyond the study")
    published = ctx.runs(study.specs(ctx))

    # 5.1 physical conventions
    sub = Section("beyond-physical", "5.1 The same matrix under physical conventions")
    sub.add(Text(
        "Conventions `physical`: dissipative Stribeck friction (the same magnitudes, resisting "
        "the motion in full), the analytic reference (velocity and acceleration from the "
        "Jacobian, no sample hold), g = 9.81, task errors in the URDF frame; ROS2 at 0.5 ms. "
        "Everything else as in section 4."))
    physical = ctx.runs(study.specs(ctx, conventions="physical"))
    cols, rows = _compare_rows(published, physical, "published", "physical")
    sub.add(ctx.table("physical_vs_published", cols, rows,
                      "variant: published versus physical conventions [rad, m, N m]",
                      fmt="{:.3e}"))
    study.matrix_tables(ctx, sub, physical, prefix="physical", what="physical conventions")
    sec.subsections.append(sub)

    # 5.2 the standard SCARA
    sub = Section("beyond-standard", "5.2 The standard SCARA under the same controllers")
    std_pub = ctx.runs(study.specs(ctx, robot="rrpr"))
    std_phy = ctx.runs(study.specs(ctx, robot="rrpr", conventions="physical"))
    sub.add(Text(
        "The standard SCARA (rrpr) with the same gains, vector for vector (joint 2 is now the "
        "elbow and joint 3 the slider, so the gains meet different inertias). Mean e2 is the "
        "variant's slider error but the standard's elbow error: compare the vertical axis "
        "through the task-space tables."))
    cols, rows = _compare_rows(published, std_pub, "rprr", "rrpr")
    sub.add(ctx.table("standard_vs_variant_published", cols, rows,
                      "variant versus standard, published conventions", fmt="{:.3e}"))
    vert = []
    for a, b, c, d in zip(published, std_pub, physical, std_phy, strict=True):
        vert.append([a.info.trajectory, a.info.controller,
                     *(float(np.abs(x.task_positions()[1][:, 2] - x.task_positions()[0][:, 2])
                             .mean()) for x in (a, b, c, d))])
    sub.add(ctx.table("vertical_error", ["trajectory", "controller", "rprr published",
                                         "rrpr published", "rprr physical", "rrpr physical"],
                      vert, "mean |z error| of the tool [m]: the vertical axis that the variant "
                      "moves with joint 2 and the standard SCARA with joint 3", fmt="{:.3e}"))
    study.matrix_tables(ctx, sub, std_pub, prefix="standard", what="standard SCARA, "
                        "published conventions")
    sec.subsections.append(sub)

    # 5.3 contour error and chattering
    sub = Section("beyond-contour", "5.3 Contour error and chattering")
    allruns = published + std_pub + physical + std_phy
    cols, rows = extra_rows(allruns)
    conv = [r.info.conventions for r in allruns]
    rows = [[c, *row] for c, row in zip(conv, rows, strict=True)]
    sub.add(Text(
        "Contour error is the distance of the tool from the reference path (the curve, not "
        "the moving target), the thesis's future work; chattering is the total variation of "
        "u per second, summed over the joints."))
    sub.add(ctx.table("contour_chattering", ["conventions", *cols], rows,
                      "contour error, RMS joint-2 error, mean |u| and chattering of every run",
                      fmt="{:.3e}"))

    def draw_bars(fig):
        ax1, ax2 = fig.subplots(1, 2)
        labels = sorted({(r[0], r[1], r[2]) for r in rows})
        width = 0.27
        x = np.arange(len(labels))
        for k, c in enumerate(CONTROLLER_ORDER):
            cont = [next(r[4] for r in rows if (r[0], r[1], r[2]) == lab and r[3] == c)
                    for lab in labels]
            chat = [next(r[8] for r in rows if (r[0], r[1], r[2]) == lab and r[3] == c)
                    for lab in labels]
            ax1.bar(x + (k - 1) * width, cont, width, label=c, color=CONTROLLER_COLORS[c])
            ax2.bar(x + (k - 1) * width, chat, width, label=c, color=CONTROLLER_COLORS[c])
        for ax, title in ((ax1, "mean contour error [m]"),
                          (ax2, "chattering: total variation of u [N m/s]")):
            ax.set_yscale("log")
            ax.set_xticks(x, [f"{a[:4]} {b} {t}" for a, b, t in labels], fontsize=6,
                          rotation=70, ha="right")
            ax.set_title(title, fontsize=9)
            ax.legend(fontsize=7)

    sub.add(ctx.figure("contour_chattering", draw_bars, "contour error and chattering per "
                       "run (conventions, robot, trajectory)", size=(13, 4.5)))
    sec.subsections.append(sub)

    # 5.4 the adaptive estimate against the torque the plant needs
    sub = Section("beyond-adaptive", "5.4 The adaptive estimate against the needed torque")
    traj = study.trajectories(ctx)[0]
    runs = {c: r for c, r in (("published", published), ("physical", physical))
            for r in r if r.info.controller == "apd-smc"
            and r.info.trajectory == traj}

    def draw_adaptive(fig):
        axes = fig.subplots(2, 4)
        for i, (conv_name, r) in enumerate(runs.items()):
            robot = load_robot("rprr", gravity=r.info.gravity)
            ref = make_reference(robot, traj, "analytic", warn=False)
            q, dq, ddq = ref.evaluate(r.t)
            fric = Friction(r.info.friction)
            from scara_pin.dynamics import inverse_dynamics

            needed = inverse_dynamics(robot, q, dq, ddq) + fric.torque(dq)
            for j in range(4):
                ax = axes[i, j]
                ax.plot(r.t, needed[:, j], "k", lw=1, label="needed: rnea(ref) + f(dq_ref)")
                ax.plot(r.t, r.tau_hat[:, j], color="tab:green", lw=0.8, label="tau_hat")
                ax.plot(r.t, r.u[:, j], color="tab:gray", lw=0.4, alpha=0.6, label="u")
                ax.set_title(f"{conv_name}: joint {j + 1}", fontsize=8)
                ax.tick_params(labelsize=7)
        axes[0, 0].legend(fontsize=6)
        fig.tight_layout()

    sub.add(Text(
        "APD-SMC's estimate tau_hat (Eq. 4.10) against the torque the plant needs to follow "
        "the reference exactly: inverse dynamics on the analytic reference plus the friction "
        f"at the reference velocity (variant, {traj}). Under the published friction sign the "
        "needed Coulomb part has the opposite sign to the dissipative one."))
    sub.add(ctx.figure("adaptive_estimate", draw_adaptive, f"tau_hat, u and the needed torque, "
                       f"variant, {traj}, APD-SMC", size=(13, 6)))
    sec.subsections.append(sub)

    # 5.5 the published closed-form model as the plant
    sub = Section("beyond-closed-form", "5.5 The published closed-form model as the plant")
    cf = ctx.runs(study.specs(ctx, plant="rprr-code"))
    rows = []
    for a, b in zip(published, cf, strict=True):
        ja, jb = joint_error(a), joint_error(b)
        rows.append([a.info.trajectory, a.info.controller,
                     *(x for j in (0, 2, 3) for x in (ja["mean"][j], jb["mean"][j])),
                     ja["mean"][1] - jb["mean"][1],
                     float(torque(a)["peak_abs"][[0, 2, 3]].max()),
                     float(torque(b)["peak_abs"][[0, 2, 3]].max())])
    cols = ["trajectory", "controller"] + [f"mean e{j} {p}" for j in (1, 3, 4)
                                           for p in ("Pinocchio", "closed form")] + \
        ["mean e2 difference", "peak |u| revolute Pinocchio", "peak |u| revolute closed form"]
    sub.add(Text(
        "The study's matrix again, with everything equal except the plant: the appendix "
        "code's M, C, G (with its errors, section 2) instead of Pinocchio's rigid-body model. "
        "The difference is what the equation errors did to the published tracking results. "
        "The slider (joint 2) is decoupled and its row is right in both models, so its error "
        "is unchanged; the errors act on the planar joints."))
    sub.add(ctx.table("closed_form_plant", cols, rows, "variant, published conventions: "
                      "Pinocchio plant versus the published closed-form plant [rad, m, N m]",
                      fmt="{:.3e}"))
    ratios = [abs(r[3] - r[2]) / max(abs(r[2]), 1e-12) for r in rows]
    ctx.finding(f"Running the study with its own erroneous closed-form model as the plant "
                f"changes joint 1's mean error by {100 * min(ratios):.2g}-"
                f"{100 * max(ratios):.2g} % against the Pinocchio plant; the slider is "
                "unaffected (its row of the model is right).")
    sub.add(Text(f"The mean error of joint 1 changes by {100 * min(ratios):.2g} to "
                 f"{100 * max(ratios):.2g} % between the two plants; the largest revolute "
                 f"torque peak moves from {max(r[9] for r in rows):.3g} to "
                 f"{max(r[10] for r in rows):.3g} N m."))
    sec.subsections.append(sub)

    # 5.6 animations
    sub = Section("beyond-animations", "5.6 Animations (Meshcat)")
    from scara_pin.viz import ViewItem, write_html

    anim_dir = ctx.out / "animations"
    anim_dir.mkdir(exist_ok=True)
    by = {(r.info.robot, r.info.trajectory, r.info.controller): r
          for r in physical + std_phy}
    sub.add(Text("Self-contained HTML animations (open in a browser; no server needed): both "
                 "robots side by side under APD-SMC, physical conventions, with the reference "
                 "path (blue) and the actual tool path (red)."))
    for t in study.trajectories(ctx):
        items = [ViewItem(load_robot(n), by[(n, t, "apd-smc")], (0.0, y, 0.0))
                 for n, y in (("rprr", -0.6), ("rrpr", 0.6))]
        write_html(anim_dir / f"{t}.html", items, overwrite=True)
        sub.add(Link(f"animations/{t}.html", f"{t}: rprr (left) and rrpr (right)"))
        ctx.note(f"  animation {t} written")
    sec.subsections.append(sub)
    return sec


if __name__ == "__main__":
    raise SystemExit(section_main("beyond"))
