"""Beyond the study: physical conventions, the standard SCARA, contour error, chattering,
the adaptive estimate, the published closed-form plant, and animations."""

from __future__ import annotations

import numpy as np

from scara_pin.control.controller import STUDY_CONTROLLERS
from scara_pin.core.document import Link, Section, Text
from scara_pin.dynamics.friction import Friction
from scara_pin.dynamics.terms import inverse_dynamics
from scara_pin.metrics.tables import extra_rows
from scara_pin.metrics.tracking import joint_error, task_rms, torque
from scara_pin.model.robot import load_robot
from scara_pin.motion.trajectory import make_reference
from scara_pin.report import study_runs
from scara_pin.sim.figures import CONTROLLER_COLORS
from scara_pin.viz.scene import ViewItem, viewer, write_html
from scara_pin.viz.still import draw_still

#: A mean slider error difference below this [m] is round-off (errors are ~1e-6 m).
ROUND_OFF_M = 1e-12


def _revolute_peak(r) -> float:
    """Largest peak |u| over the revolute joints [N m] (never mixed with the slider's N)."""
    units = r.info.joint_units
    return float(max(torque(r)["peak_abs"][j] for j in range(len(units)) if units[j] == "rad"))


def _slider(r) -> int:
    return r.info.joint_units.index("m")


def _compare_rows(left, right, left_name, right_name):
    """Per run pair: the slider's mean error [m], the RMS task error [m], the revolute
    joints' peak torque [N m] and the slider's peak force [N], for both runs."""
    rows = []
    for a, b in zip(left, right, strict=True):
        pair = []
        for f in (lambda r: joint_error(r)["mean"][_slider(r)], task_rms, _revolute_peak,
                  lambda r: torque(r)["peak_abs"][_slider(r)]):
            pair += [float(f(a)), float(f(b))]
        rows.append([a.info.trajectory, a.info.controller, *pair])
    names = [("mean slider error", "m"), ("RMS task error", "m"),
             ("peak |u| revolute", "N m"), ("peak |u| slider", "N")]
    cols = ["trajectory", "controller", *(f"{n} {w} [{u}]" for n, u in names
                                          for w in (left_name, right_name))]
    units = [None, None, *(u for _, u in names for _ in (0, 1))]
    return cols, rows, units


def build(ctx) -> Section:
    sec = Section("beyond", "5. Beyond the study")
    published = ctx.checked_runs(study_runs.specs(ctx))
    physical = ctx.checked_runs(study_runs.specs(ctx, conventions="physical"))
    sec.subsections.append(physical_conventions(ctx, published, physical))
    sub, standard = standard_scara(ctx, published, physical)
    sec.subsections += [sub, contour_and_chattering(ctx, physical),
                        adaptive_estimate(ctx, published[0], physical[0]),
                        closed_form_plant(ctx, published), animations(ctx, physical[0] + standard)]
    return sec


def physical_conventions(ctx, published, physical) -> Section:
    """5.1: the study's matrix under physical conventions, beside the published one
    (``published``, ``physical``: runs at dt and at dt/4)."""
    sub = Section("beyond-physical", "5.1 The same matrix under physical conventions")
    sub.add(Text(
        "Conventions `physical`: dissipative Stribeck friction (the same magnitudes, resisting "
        "the motion in full), the analytic reference (velocity and acceleration from the "
        "Jacobian, no sample hold), g = 9.81, task errors in the URDF frame; ROS2 at 0.5 ms. "
        "Everything else as in section 4."))
    cols, rows, units = _compare_rows(published[0], physical[0], "published", "physical")
    _, fine_rows, _ = _compare_rows(published[1], physical[1], "published", "physical")
    sub.add(ctx.table("physical_vs_published", cols, rows,
                      "variant: published versus physical conventions", fmt="{:.3e}",
                      units=units, fine=fine_rows, reason=study_runs.HELD_REASON))
    study_runs.matrix_tables(ctx, sub, *physical, prefix="physical",
                             what="physical conventions")
    return sub


def _vertical_rows(*runs) -> list[list]:
    """Per path and controller: the tool's mean |z error| [m] of each of ``runs``."""
    rows = []
    for group in zip(*runs, strict=True):
        a = group[0]
        rows.append([a.info.trajectory, a.info.controller,
                     *(float(np.abs(x.task_positions()[1][:, 2] - x.task_positions()[0][:, 2])
                             .mean()) for x in group)])
    return rows


def standard_scara(ctx, published, physical) -> tuple[Section, list]:
    """5.2: the standard SCARA with the study's gains, vector for vector; returns the
    subsection and the standard SCARA's physical-convention runs (at dt)."""
    sub = Section("beyond-standard", "5.2 The standard SCARA under the same controllers")
    std_pub, std_pub_fine = ctx.checked_runs(study_runs.specs(ctx, robot="rrpr"))
    std_phy, std_phy_fine = ctx.checked_runs(study_runs.specs(ctx, robot="rrpr",
                                                              conventions="physical"))
    sub.add(Text(
        "The standard SCARA (rrpr) with the study's gains, vector for vector. This is not a "
        "fair comparison: joint 2 is now the elbow and joint 3 the slider, so the slider "
        "gets Kp 1250 instead of 2500 and every gain meets a different inertia. Section 7 "
        "compares the two robots with gains designed for each by one rule. Here the slider "
        "is compared with the slider (joint 2 of rprr, joint 3 of rrpr)."))
    cols, rows, units = _compare_rows(published[0], std_pub, "rprr", "rrpr")
    _, fine_rows, _ = _compare_rows(published[1], std_pub_fine, "rprr", "rrpr")
    sub.add(ctx.table("standard_vs_variant_published", cols, rows,
                      "variant versus standard with the study's gains, published "
                      "conventions", fmt="{:.3e}", units=units, fine=fine_rows,
                      reason=study_runs.HELD_REASON))
    sub.add(ctx.table("vertical_error", ["trajectory", "controller", "rprr published [m]",
                                         "rrpr published [m]", "rprr physical [m]",
                                         "rrpr physical [m]"],
                      _vertical_rows(published[0], std_pub, physical[0], std_phy),
                      "mean |z error| of the tool: the vertical axis that the variant "
                      "moves with joint 2 and the standard SCARA with joint 3", fmt="{:.3e}",
                      units=[None, None, "m", "m", "m", "m"],
                      fine=_vertical_rows(published[1], std_pub_fine, physical[1],
                                          std_phy_fine)))
    study_runs.matrix_tables(ctx, sub, std_pub, std_pub_fine, prefix="standard",
                             what="standard SCARA, published conventions",
                             reason=study_runs.HELD_REASON)
    return sub, std_phy


def contour_and_chattering(ctx, physical) -> Section:
    """5.3: contour error and chattering of the variant under physical conventions."""
    sub = Section("beyond-contour", "5.3 Contour error and chattering")
    variant, fine = physical
    cols, rows, units = extra_rows(variant)
    _, fine_rows, _ = extra_rows(fine)
    sub.add(Text(
        "Contour error is the distance of the tool from the reference path (the curve, not "
        "the moving target), the thesis's future work. Chattering is per joint, in the "
        "joint's unit: the total variation per second of u averaged over 5 ms bins, a "
        "figure that converges as the step shrinks (the total variation of the raw samples "
        "grows with their number). Variant, physical conventions, checked against dt/4."))
    chatter = sub.add(ctx.table("contour_chattering", cols, rows,
                                "contour error, RMS task error, mean |u| and chattering per "
                                "joint", fmt="{:.3e}", units=units, fine=fine_rows))
    j1 = [j for j, u in enumerate(variant[0].info.joint_units) if u == "rad"][0]
    chat_u1 = f"chattering u{j1 + 1} [{variant[0].info.torque_units[j1]}/s]"

    def draw_bars(fig):
        ax1, ax2 = fig.subplots(1, 2)
        trajs = sorted({r[1] for r in rows})
        width = 0.27
        x = np.arange(len(trajs))
        for k, c in enumerate(STUDY_CONTROLLERS):
            cont = [chatter.value("contour mean [m]", trajectory=t, controller=c)
                    for t in trajs]
            chat = [chatter.value(chat_u1, trajectory=t, controller=c) for t in trajs]
            ax1.bar(x + (k - 1) * width, cont, width, label=c, color=CONTROLLER_COLORS[c])
            ax2.bar(x + (k - 1) * width, chat, width, label=c, color=CONTROLLER_COLORS[c])
        for ax, label in ((ax1, "mean contour error [m]"),
                          (ax2, "chattering of u1 [N m/s]")):
            ax.set_yscale("log")
            ax.set_xticks(x, trajs, fontsize=9)
            ax.set_xlabel("trajectory", fontsize=9)
            ax.set_ylabel(label, fontsize=9)
        ax1.legend(fontsize=8, loc="best", framealpha=0.9)
        fig.tight_layout()

    sub.add(ctx.figure("contour_chattering", draw_bars, "variant, physical conventions: mean "
                       "contour error and joint 1's chattering per trajectory and controller",
                       size=(11, 4.5)))
    return sub


def adaptive_estimate(ctx, published, physical) -> Section:
    """5.4: APD-SMC's estimate against the torque the plant needs, on the first path
    (``published``, ``physical``: the runs at dt)."""
    sub = Section("beyond-adaptive", "5.4 The adaptive estimate against the needed torque")
    traj = study_runs.trajectories(ctx)[0]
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
            needed = inverse_dynamics(robot, q, dq, ddq) + fric.torque(dq)
            for j in range(4):
                ax = axes[i, j]
                unit = r.info.torque_units[j]
                ax.plot(r.t, r.u[:, j], color="tab:gray", lw=0.5, alpha=0.6, label="u")
                ax.plot(r.t, r.tau_hat[:, j], color="tab:green", lw=1.0, label="tau_hat")
                ax.plot(r.t, needed[:, j], "k--", lw=1.0, label="needed: rnea(ref) + f(dq_ref)")
                ax.set_title(f"{conv_name}: joint {j + 1}", fontsize=9)
                ax.set_xlabel("t [s]", fontsize=8)
                ax.set_ylabel(f"torque [{unit}]", fontsize=8)
                ax.tick_params(labelsize=7)
        axes[0, 0].legend(fontsize=7)
        fig.tight_layout()

    sub.add(Text(
        "APD-SMC's estimate tau_hat (Eq. 4.10) against the torque the plant needs to follow "
        "the reference exactly: inverse dynamics on the analytic reference plus the friction "
        f"at the reference velocity (variant, {traj}). Under the published friction sign the "
        "needed Coulomb part has the opposite sign to the dissipative one."))
    sub.add(ctx.figure("adaptive_estimate", draw_adaptive, f"tau_hat, u and the needed torque, "
                       f"variant, {traj}, APD-SMC", size=(13, 6)))
    return sub


def _plant_rows(pinocchio, closed_form) -> list[list]:
    """Per run pair (both at the same step): the planar joints' mean errors on each plant
    [rad], the slider's difference [m], the revolute peaks [N m]."""
    rows = []
    for a, b in zip(pinocchio, closed_form, strict=True):
        ja, jb = joint_error(a), joint_error(b)
        rows.append([a.info.trajectory, a.info.controller,
                     *(x for j in (0, 2, 3) for x in (ja["mean"][j], jb["mean"][j])),
                     ja["mean"][1] - jb["mean"][1],
                     float(torque(a)["peak_abs"][[0, 2, 3]].max()),
                     float(torque(b)["peak_abs"][[0, 2, 3]].max())])
    return rows


def _plant_changes(plants) -> str:
    """What the closed-form plant changes, from table closed_form_plant: each planar
    joint's largest change of its mean error (and its sign flips), and the slider's."""
    changes = []
    for j in (1, 3, 4):
        a = np.array(plants.column(f"mean e{j} Pinocchio [rad]"))
        b_ = np.array(plants.column(f"mean e{j} closed form [rad]"))
        flips = int(np.sum(np.sign(a) != np.sign(b_)))
        changes.append(f"joint {j} by up to {np.abs(a - b_).max():.2g} rad"
                       + (f" (its sign flips in {flips} of {len(a)} runs)" if flips else ""))
    slider = float(np.abs(plants.column("mean e2 difference [m]")).max())
    # the two plants compute the slider's row in different code: equal up to round-off
    slider_words = (f"{slider:.2g} m, round-off (its row of the model is right)"
                    if slider < ROUND_OFF_M else f"{slider:.2g} m")
    return (f"changes the mean joint errors against the Pinocchio plant: {', '.join(changes)}"
            f"; the slider's by {slider_words}")


def closed_form_plant(ctx, published) -> Section:
    """5.5: the study's matrix with the appendix code's M, C, G as the plant."""
    sub = Section("beyond-closed-form", "5.5 The published closed-form model as the plant")
    cf, cf_fine = ctx.checked_runs(study_runs.specs(ctx, plant="rprr-code"))
    cols = ["trajectory", "controller"] + [f"mean e{j} {p} [rad]" for j in (1, 3, 4)
                                           for p in ("Pinocchio", "closed form")] + \
        ["mean e2 difference [m]", "peak |u| revolute Pinocchio [N m]",
         "peak |u| revolute closed form [N m]"]
    sub.add(Text(
        "The study's matrix again, with everything equal except the plant: the appendix "
        "code's M, C, G (with its errors, section 2) instead of Pinocchio's rigid-body model. "
        "The difference is what the equation errors did to the published tracking results. "
        "The slider (joint 2) is decoupled and its row is right in both models, so its error "
        "is unchanged; the errors act on the planar joints."))
    plants = sub.add(ctx.table("closed_form_plant", cols, _plant_rows(published[0], cf),
                               "variant, published conventions: Pinocchio plant versus the "
                               "published closed-form plant", fmt="{:.3e}",
                               units=[None, None, *["rad"] * 6, "m", "N m", "N m"],
                               fine=_plant_rows(published[1], cf_fine),
                               reason=study_runs.HELD_REASON))
    words = _plant_changes(plants)
    ctx.finding("Running the study with its own erroneous closed-form model as the plant "
                + words + ".")
    peaks = (max(plants.column("peak |u| revolute Pinocchio [N m]")),
             max(plants.column("peak |u| revolute closed form [N m]")))
    sub.add(Text(f"The closed-form plant {words}. The largest revolute torque peak moves from "
                 f"{peaks[0]:.3g} to {peaks[1]:.3g} N m."))
    return sub


def animations(ctx, runs) -> Section:
    """5.6: self-contained HTML animations of both robots under APD-SMC (``runs``: both
    robots' physical-convention runs)."""
    sub = Section("beyond-animations", "5.6 Animations (Meshcat)")
    anim_dir = ctx.out / "animations"
    anim_dir.mkdir(exist_ok=True)
    by = {(r.info.robot, r.info.trajectory, r.info.controller): r for r in runs}
    sub.add(Text("Self-contained HTML animations (open in a browser; no server needed): both "
                 "robots side by side under APD-SMC, physical conventions, with the reference "
                 "path (blue) and the actual tool path (red)."))
    with viewer() as vis:  # one server for every file
        for t in study_runs.trajectories(ctx):
            items = [ViewItem(load_robot(n), by[(n, t, "apd-smc")], (0.0, y, 0.0))
                     for n, y in (("rprr", -0.6), ("rrpr", 0.6))]
            write_html(anim_dir / f"{t}.html", items, overwrite=True, vis=vis)
            sub.add(ctx.figure(
                f"animation_{t}", lambda fig, items=items, t=t: draw_still(fig, items, title=t),
                f"A still of the animation {t}: each arm at the start, the middle and the end "
                "of its run, the reference path (blue) and the actual tool path (red, "
                "dashed); rprr at y = -0.6 m, rrpr at y = +0.6 m.", size=(10, 6.5)))
            sub.add(Link(f"animations/{t}.html", f"{t}: rprr (left) and rrpr (right)"))
            ctx.note(f"  animation {t} written")
    return sub
