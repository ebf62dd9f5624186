"""The study's runs as sections 4 and 5 make them: its paths and horizon (fewer and
shorter in a quick report), its 3 controllers x 4 paths per robot and conventions, and its
three tables per path (joint errors, torques, task errors) checked at dt/4.
"""

from __future__ import annotations

from ..control.controller import STUDY_CONTROLLERS
from ..core.document import Section
from ..metrics.tables import joint_error_rows, task_error_rows, torque_rows
from ..motion.trajectory import STUDY_TRAJECTORIES
from ..sim.spec import RunSpec

FMT = "{:.3e}"
#: Why published-convention numbers may not converge (found in the step study below).
HELD_REASON = ("Cause: the held reference jumps every 1/999.5 s and each jump kicks the "
               "stiff joint-4 mode (see the step study); quantities marked here depend on "
               "how a step resolves that kick.")


def trajectories(ctx) -> tuple[str, ...]:
    """The study's paths: all four, or two in a quick report."""
    return ("linear-1", "circle-2") if ctx.quick else tuple(STUDY_TRAJECTORIES)


def horizon(ctx) -> float | None:
    """The runs' end time [s]: each path's own (None), or 1 s in a quick report."""
    return 1.0 if ctx.quick else None


def specs(ctx, robot="rprr", conventions="published", controllers=STUDY_CONTROLLERS,
          **kw) -> list[RunSpec]:
    """The study's runs of ``robot``: every path x controller, with ``conventions``."""
    return [RunSpec(robot, t, c, conventions, t_end=horizon(ctx), **kw)
            for t in trajectories(ctx) for c in controllers]


def matrix_tables(ctx, sec: Section, results, fine, *, prefix: str, what: str,
                  reason: str = "") -> int:
    """The study's three tables per trajectory (joint errors, torques, task errors), each
    checked against the runs at dt/4. Returns the number of unconverged values."""
    by_traj: dict[str, list] = {}
    fine_by: dict[str, list] = {}
    for r, f in zip(results, fine, strict=True):
        by_traj.setdefault(r.info.trajectory, []).append(r)
        fine_by.setdefault(r.info.trajectory, []).append(f)
    marks = 0
    for traj, runs in by_traj.items():
        s = runs[0].info
        setup = (f"{what}; {s.robot}, {traj}; friction {s.friction}, reference "
                 f"{s.reference}, g = {s.gravity}; {s.integrator}, dt = {s.dt:.4g} s, "
                 f"t_end = {runs[0].t[-1]:.3g} s.")
        sub = Section(f"{prefix}-{traj}", f"{traj}")
        for kind, fn in (("joint_errors", joint_error_rows), ("torques", torque_rows),
                         ("task_errors", task_error_rows)):
            cols, rows, units = fn(runs)
            _, fine_rows, _ = fn(fine_by[traj])
            frame = f" ({s.task_frame} frame)" if kind == "task_errors" else ""
            t = ctx.table(f"{prefix}_{traj}_{kind}".replace("-", "_"), cols, rows,
                          f"{kind.replace('_', ' ')}{frame}: {setup}", fmt=FMT, units=units,
                          fine=fine_rows, reason=reason)
            marks += len(t.marks)
            sub.add(t)
        sec.subsections.append(sub)
    return marks
