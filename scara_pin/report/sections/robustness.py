"""Robustness: the three controllers with fixed (study) gains under payload and friction changes."""

from __future__ import annotations

from scara_pin.control.controller import STUDY_CONTROLLERS
from scara_pin.core.document import Section, Text
from scara_pin.metrics.tracking import joint_error, task_rms, torque
from scara_pin.sim.batch import Failure
from scara_pin.sim.figures import CONTROLLER_COLORS
from scara_pin.sim.spec import RunSpec

ROBOTS = ("rprr", "rrpr")


def build(ctx) -> Section:
    sec = Section("robustness", "6. Robustness to payload and friction")
    payloads = (0.0, 2.0) if ctx.quick else (0.0, 0.5, 1.0, 1.5, 2.0)
    frictions = (0.5, 2.0) if ctx.quick else (0.5, 0.75, 1.0, 1.5, 2.0)
    t_end = 1.0 if ctx.quick else None
    traj = "linear-1"
    sec.add(Text(_intro(traj, payloads, frictions)))
    coarse_data, data = perturbations(ctx, sec, traj, payloads, frictions, t_end)
    worst_apd, worst_pd, apd_vs_pd = spread_table(ctx, sec, coarse_data, data, payloads,
                                                  frictions)
    rates = (1e3, 1e4, 1e5)
    survivors = sampled_data(ctx, sec, traj, rates)
    words(ctx, sec, worst_apd, worst_pd, apd_vs_pd, survivors, rates)
    return sec


def _intro(traj: str, payloads, frictions) -> str:
    """The section's opening paragraph: the perturbations, the metric, the friction."""
    return (
        "The study calls APD-SMC model free and robust with fixed gains but tests only the "
        "nominal robot. Here the same gains run the variant and the standard SCARA along "
        f"{traj} (published conventions) with a payload of {payloads[0]:g} to "
        f"{payloads[-1]:g} kg on the tool, and with the friction forces scaled by "
        f"{frictions[0]:g} to {frictions[-1]:g}. Metric: the RMS task-space position error "
        "sqrt(mean ||FK(qd) - FK(q)||^2) [m] of the tool's position. The friction is the "
        "published one (Eq. 4.11 with its sign as printed): its Coulomb and Stribeck part "
        "pushes along the velocity and adds energy, and only the viscous part dissipates, "
        "so scaling it up can lower PD's error; the physical, dissipative friction is "
        "studied with designed gains in sections 7 and 8. The same study as a resumable "
        "sweep: `scara-pin sweep scenarios/payload_friction.toml`. Values at dt/4, checked "
        "against dt.")


def perturbations(ctx, sec: Section, traj: str, payloads, frictions, t_end: float | None):
    """Table and figure robustness: the study's gains under payload and friction
    scaling; returns the RMS task errors [m] at dt and at dt/4 by (perturbation, robot,
    controller, value)."""
    studies = {"payload": [RunSpec(r, traj, c, "published", payload=p, t_end=t_end) for r in ROBOTS
                           for c in STUDY_CONTROLLERS for p in payloads],
               "friction_scale": [RunSpec(r, traj, c, "published", friction_scale=f,
                                          t_end=t_end)
                                  for r in ROBOTS for c in STUDY_CONTROLLERS for f in frictions]}
    rows, fine_rows, coarse_data, fine_data = [], [], {}, {}
    for what, specs in studies.items():
        results, fine = ctx.checked_runs(specs)
        for s, r, f in zip(specs, results, fine, strict=True):
            value = getattr(s, what)
            for run, out, store in ((r, rows, coarse_data), (f, fine_rows, fine_data)):
                err = task_rms(run)
                store[(what, s.robot, s.controller, value)] = err
                slider = run.info.joint_units.index("m")
                revolute = [j for j, u in enumerate(run.info.joint_units) if u == "rad"]
                peak = torque(run)["peak_abs"]
                out.append([what, value, s.robot, s.controller, err,
                            float(joint_error(run)["mean"][slider]),
                            float(peak[revolute].max()), float(peak[slider])])
    data = fine_data  # the quoted values are at dt/4
    sec.add(ctx.table("robustness", ["perturbation", "value", "robot", "controller",
                                     "RMS task error [m]", "mean error of the slider [m]",
                                     "peak |u| revolute [N m]", "peak |u| slider [N]"], rows,
                      f"fixed study gains under payload [kg] and friction scaling, {traj}, "
                      "published conventions", fmt="{:.4g}",
                      units=[None, None, None, None, "m", "m", "N m", "N"], fine=fine_rows))

    def draw(fig):
        axes = fig.subplots(2, 2)
        for i, (what, values, label) in enumerate((("payload", payloads, "payload [kg]"),
                                                   ("friction_scale", frictions,
                                                    "friction scale"))):
            for j, robot in enumerate(ROBOTS):
                ax = axes[i, j]
                for c in STUDY_CONTROLLERS:
                    ax.plot(values, [data[(what, robot, c, v)] for v in values], "o-",
                            color=CONTROLLER_COLORS[c], label=c)
                ax.set_yscale("log")
                ax.set_xlabel(label, fontsize=8)
                ax.set_ylabel("RMS task error [m]", fontsize=8)
                ax.set_title(f"{robot}: {label}", fontsize=9)
                ax.tick_params(labelsize=7)
        axes[0, 0].legend(fontsize=7)
        fig.tight_layout()

    sec.add(ctx.figure("robustness", draw, "RMS task-space error against payload and friction "
                       "scaling, fixed study gains", size=(10, 7)))
    return coarse_data, data


def _spread_rows(values_of: dict, payloads, frictions) -> list[list]:
    """Per perturbation, robot and controller: the best and worst RMS error [m] and
    their ratio."""
    out = []
    for what, values in (("payload", payloads), ("friction_scale", frictions)):
        for robot in ROBOTS:
            for c in STUDY_CONTROLLERS:
                errs = [values_of[(what, robot, c, v)] for v in values]
                out.append([what, robot, c, min(errs), max(errs), max(errs) / min(errs)])
    return out


def spread_table(ctx, sec: Section, coarse_data: dict, data: dict, payloads, frictions):
    """Table robustness_spread; returns (APD-SMC's worst/best ratio, PD's, and the
    largest ratio of APD-SMC's error to PD's at the same perturbation)."""
    growth = _spread_rows(data, payloads, frictions)
    sec.add(ctx.table("robustness_spread", ["perturbation", "robot", "controller",
                                            "best RMS [m]", "worst RMS [m]", "worst/best"],
                      _spread_rows(coarse_data, payloads, frictions), "spread of the RMS "
                      "task error over each perturbation range",
                      units=[None, None, None, "m", "m", "1"], fine=growth))
    worst_apd = max(g[5] for g in growth if g[2] == "apd-smc")
    worst_pd = max(g[5] for g in growth if g[2] == "pd")
    apd_vs_pd = max(data[(w, r, "apd-smc", v)] / data[(w, r, "pd", v)]
                    for (w, r, c, v) in data if c == "apd-smc")
    return worst_apd, worst_pd, apd_vs_pd


def sampled_data(ctx, sec: Section, traj: str, rates) -> list[str]:
    """Table sampled_data: the study's gains under a zero-order hold at each of ``rates``
    [Hz]; returns the controller-rate pairs that stayed stable at dt and at dt/4."""
    specs = [RunSpec("rprr", traj, c, "physical", t_end=0.05, control_rate=rate)
             for c in STUDY_CONTROLLERS for rate in rates]
    runs, fine_runs = ctx.checked_runs(specs, failures="record")  # a divergence recorded
    stab_rows, stab_fine, stable = [], [], {}
    for s, run, finer in zip(specs, runs, fine_runs, strict=True):
        status, fine_status = (r.status if isinstance(r, Failure) else "ok"
                               for r in (run, finer))
        stable[(s.controller, s.control_rate)] = status == fine_status == "ok"
        # the table quotes the finer run (its fine rows) beside the status at the step
        for out, r, st in ((stab_rows, run, status), (stab_fine, finer, fine_status)):
            detail = r.error.split(";")[0] if isinstance(r, Failure) else ""
            out.append([s.controller, s.control_rate, st, status, detail])
    sec.add(ctx.table("sampled_data", ["controller", "control rate [Hz]", "status",
                                       "status at the step (4 x)", "detail"],
                      stab_rows, "the study's gains under sampled-data control (zero-order "
                      "hold, variant, linear-1, first 50 ms, physical conventions), at a "
                      "quarter of the integration step and at the step", fine=stab_fine))
    return [f"{c} at {r:g} Hz" for (c, r), ok in stable.items() if ok]


def words(ctx, sec: Section, worst_apd: float, worst_pd: float, apd_vs_pd: float,
          survivors: list[str], rates) -> None:
    """The section's finding and words, from its tables' figures."""
    ctx.finding(f"With fixed study gains, APD-SMC's RMS task error changes by at most a factor "
                f"{worst_apd:.2f} over 0-2 kg of payload or 0.5-2x friction and stays below "
                f"{apd_vs_pd:.3f} times PD's; but the gains do not survive a digital "
                "controller: " + (f"only {', '.join(survivors)} stayed stable." if survivors
                                  else f"every controller diverged at "
                                  f"{', '.join(f'{r:g}' for r in rates)} Hz."))
    sec.add(Text(
        f"Over these ranges APD-SMC's RMS error varies by at most a factor {worst_apd:.2f} "
        f"(PD's by {worst_pd:.2f}), and it stays at most {apd_vs_pd:.3f} times PD's error at "
        "the same perturbation: with these gains, in simulation, the adaptive controller keeps "
        "its advantage under payload and friction changes. What the gains do not survive is a "
        "digital controller: under sampled-data control "
        + (f"only {', '.join(survivors)} stayed stable" if survivors else
           f"every controller diverged at {', '.join(f'{r:g}' for r in rates)} Hz")
        + ". Joint 4 (Izz 0.0002 kg m^2) with Kd = 1225 N m s/rad has a closed-loop pole near "
        "-7e6 1/s; a zero-order hold is stable only for sample periods well below its time "
        "constant, i.e. rates of MHz. See `scenarios/controller_rate.toml` for the gains and "
        "rates that are stable."))
