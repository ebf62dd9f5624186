"""Gains a digital controller can run: zero-order hold at 1 and 4 kHz, two robots, every
registered controller."""

from __future__ import annotations

from scara_pin.controllers import (
    CONTROLLERS,
    DIGITAL_BANDWIDTH_FRACTION,
    Gains,
    default_gains,
)
from scara_pin.experiments import Failure
from scara_pin.metrics import task_rms, torque, yaw_error
from scara_pin.model import load_robot
from scara_pin.output import verdicts
from scara_pin.output.document import Section, Text
from scara_pin.output.sections.fair import missed
from scara_pin.output.verdicts import MISSED, RATE, RMS, YAW
from scara_pin.sim.spec import RunSpec

ROBOTS = ("rprr", "rrpr")
RATES_HZ = (1000.0, 4000.0)
#: Stated torque limits per joint role [N m for revolute joints, N for the slider].
LIMITS = {"revolute": 30.0, "tool": 10.0, "slider": 200.0}
FMT = "{:.4g}"


def limits(robot_name: str) -> list[float]:
    robot = load_robot(robot_name)
    out = []
    for j, kind in enumerate(robot.joint_kinds):
        out.append(LIMITS["slider"] if kind == "prismatic" else
                   LIMITS["tool"] if j == 3 else LIMITS["revolute"])
    return out


def digital_gains(robot_name: str, controller: str, rate: float) -> Gains:
    return default_gains(load_robot(robot_name), controller,
                         bandwidth_hz=DIGITAL_BANDWIDTH_FRACTION * rate)


def build(ctx) -> Section:
    sec = Section("digital", "8. Gains a digital controller can run")
    traj = "linear-1"
    t_end = 1.0 if ctx.quick else None
    sec.add(Text(
        "The study's gains are continuous-time gains: under a zero-order hold at rate 1/h "
        "a joint with inertia I and derivative gain Kd needs Kd h / I < 2, and joint 4 "
        "(I = 2e-4 kg m^2, Kd = 1225 N m s/rad) would need h < 0.33 us. Here the gains are "
        "designed for the rate: `Gains.for_robot` at a bandwidth of "
        f"{DIGITAL_BANDWIDTH_FRACTION:g} times the control rate (w h = 2 pi / 100), "
        "critically damped (computed torque: the same poles as acceleration gains), "
        "with torque limits of "
        f"{LIMITS['revolute']:g} N m (base and elbow), {LIMITS['tool']:g} N m (tool) and "
        f"{LIMITS['slider']:g} N (slider). Sampled-data control (the plant integrated by "
        f"ROS2 between samples), physical conventions, {traj}, both robots, all "
        f"{len(CONTROLLERS)} controllers; every number checked against dt/4. `scara-pin "
        "tune --control-rate 1000 --save gains.json` searches scale factors of these gains, "
        "and `scara-pin simulate --control-rate 1000 --gains gains.json` runs them."))
    specs = [RunSpec(r, traj, c, "physical", t_end=t_end, control_rate=rate,
                     gains=digital_gains(r, c, rate), torque_limit=tuple(limits(r)))
             for r in ROBOTS for rate in RATES_HZ for c in CONTROLLERS]
    results = ctx.runs(specs, failures="record")
    fine = ctx.runs([s.replace(dt=5e-4 / 4) for s in specs], failures="record")

    def rows_of(res):
        out = []
        for s, r in zip(specs, res, strict=True):
            if isinstance(r, Failure):
                out.append([s.robot, s.control_rate, s.controller, "diverged", None, None,
                            None, None, None])
                continue
            slider = r.info.joint_units.index("m")
            rev = [j for j, u in enumerate(r.info.joint_units) if u == "rad"]
            out.append([s.robot, s.control_rate, s.controller, "ok", task_rms(r),
                        yaw_error(r)["rms"], float(torque(r)["peak_abs"][rev].max()),
                        float(torque(r)["peak_abs"][slider]), missed(r)])
        return out

    rows = rows_of(results)
    table = ctx.table("digital", ["robot", RATE, "controller", "status",
                                  RMS, YAW, "peak |u| revolute [N m]",
                                  "peak |u| slider [N]", MISSED], rows,
                      "zero-order-hold control with rate-designed gains and torque limits",
                      fmt=FMT, units=[None, None, None, None, "m", "rad", "N m", "N", None],
                      fine=rows_of(fine))
    sec.add(table)
    # the study's continuous-time result beside it: the study's gains, continuous control
    cont = ctx.runs([RunSpec(r, traj, c, "physical", t_end=t_end)  # the study's torque gains
                     for r in ROBOTS for c in CONTROLLERS])
    crow = [[r.info.robot, r.info.controller, task_rms(r)] for r in cont]
    sec.add(ctx.table("digital_continuous", ["robot", "controller",
                                             "RMS task error, continuous [m]"], crow,
                      "beside it: continuous-time control with the study's gains (computed "
                      "torque with its 5 Hz default), which no digital controller can run",
                      fmt=FMT, units=[None, None, "m"]))
    ctx.shared["digital"] = {"table": table}
    ok = table.records(status="ok")
    diverged = [f"{r['controller']} on {r['robot']} at {r[RATE]:g} Hz"
                for r in table.records() if r["status"] != "ok"]
    best = {(rb, rate): verdicts.best(table, RMS, robot=rb, status="ok", **{RATE: rate})
            for rb in ROBOTS for rate in RATES_HZ}
    words = "; ".join(f"{rb} at {rate:g} Hz: {b['controller']}, {b[RMS]:.3g} m"
                      for (rb, rate), b in best.items() if b is not None)
    rms_marks = [(v, w) for i, j, v, w in table.marks if table.columns[j] == RMS]
    if rms_marks:
        words += (f" ({len(rms_marks)} of the {len(ok)} RMS errors change by more than 1 % "
                  f"at dt/4, by up to {100 * max(abs(v - w) / abs(w) for v, w in rms_marks):.1f}"
                  " %: marked in table digital)")
    sec.add(Text(
        "In words. With gains designed for the rate, "
        + (f"{len(ok)} of {len(rows)} runs stay stable" if diverged else
           "every controller stays stable on both robots at both rates")
        + ". The best RMS task error per robot and rate: " + words + ". "
        + (f"Diverged: {', '.join(diverged)}. " if diverged else "")
        + "The tool joint dominates what remains: its 2e-4 kg m^2 against the study's 6 N m "
        "Coulomb friction leaves it a stiffness I w^2 far below what would hold the friction "
        "within milliradians, so its error is friction-limited at these rates."))
    ctx.finding(
        "The study's gains diverge under any digital controller (joint 4 needs h < 0.33 us); "
        f"gains designed for the rate (bandwidth = rate/100, torque-limited) run at 1 and "
        f"4 kHz: {words} (section 8).")
    return sec
