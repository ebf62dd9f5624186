"""The reproduction's conventions against values computed by hand: the thesis's signed
maximum of u, rel_diff, the units of each joint's figures, and each cause's criterion on a
case just inside and just outside it (runs built by hand, so every value is known)."""

import numpy as np
import pytest

import scara_pin as sp
from scara_pin.sim.result import SimulationResult
from scara_pin.study import published, reproduction
from scara_pin.study.published import Figure
from scara_pin.study.reproduction import (
    CAUSES,
    STUDY_ABS_TOL,
    TOLERANCE,
    classify,
    close,
    counts,
    rel_diff,
    value_of,
)

N = 1001


def hand_run(*, u1=None, e2=0.0, trajectory="linear-1", tau_hat=None, friction=None):
    """A variant's run of 1 s: joint 2 off its reference by ``e2`` (a constant or an
    array), the tool 2 mm off in y, torques ``u1`` on joint 1 (default a sine of
    amplitude 3 around -1: signed max 2, peak |u| 4)."""
    t = np.linspace(0.0, 1.0, N)
    q_ref = np.zeros((N, 4))
    q_ref[:, 1] = 0.1
    q = q_ref.copy()
    q[:, 1] -= e2
    u = np.zeros((N, 4))
    u[:, 0] = -1.0 + 3.0 * np.sin(2 * np.pi * t) if u1 is None else u1
    p_ref = np.column_stack([np.full(N, 0.3), np.linspace(-0.1, 0.1, N), np.full(N, 0.2)])
    p = p_ref - np.array([0.0, 0.002, 0.0])
    zero = np.zeros((N, 4))
    # physical conventions: task errors in the URDF frame, as p and p_ref are given
    info = sp.simulate("rprr", trajectory, "pd", t_end=0.002).info
    return SimulationResult(t=t, q=q, dq=zero, q_ref=q_ref, dq_ref=zero, u=u,
                            tau_hat=zero if tau_hat is None else tau_hat,
                            friction=zero if friction is None else friction, p=p,
                            p_ref=p_ref, yaw=np.zeros(N), yaw_ref=np.zeros(N), info=info)


@pytest.fixture(scope="module")
def run():
    return hand_run()


def fig(kind, quantity, index, value, *, trajectory="linear-1", controller="pd"):
    unit = {"joint error": published.JOINT_UNITS, "torque": published.TORQUE_UNITS}
    u = unit[kind][index - 1] if kind in unit else "m"
    return Figure("5.x", trajectory, controller, kind, quantity, index, value, u)


def test_rel_diff_by_hand():
    assert rel_diff(1.1, 1.0) == pytest.approx(0.1)
    assert rel_diff(0.9, -1.0) == pytest.approx(1.9)  # divided by |published|
    assert rel_diff(2.0, 4.0) == pytest.approx(-0.5)  # by the published, not by ours (-1)
    assert rel_diff(0.0, 0.0) == 0.0 and rel_diff(1e-3, 0.0) == np.inf
    assert rel_diff(-1e-3, 0.0) == -np.inf


def test_close_at_its_boundaries():
    assert close(1.0 + 0.99 * TOLERANCE, 1.0) and not close(1.0 + 1.01 * TOLERANCE, 1.0)
    assert close(-1.0 - 0.99 * TOLERANCE, -1.0) and not close(-1.0 + 1.01 * TOLERANCE, -1.0)
    assert close(4.9e-5, 0.0) and not close(5.1e-5, 0.0)  # half of a printed 0's last digit


def test_the_torque_figure_is_the_signed_maximum_the_thesis_defines(run):
    """u1 = -1 + 3 sin: the signed max is 2 (max u), the peak |u| is 4."""
    assert value_of(fig("torque", "max", 1, 0.0), run) == pytest.approx(2.0, abs=1e-6)
    peak = reproduction.signals(fig("torque", "max", 1, 0.0), run)["peak |u|"]
    assert peak == pytest.approx(4.0, abs=1e-6)


def test_joint_and_task_figures_by_hand():
    """e2 = 0.01 + 0.002 sin (mean 0.01 m, SD 0.002 / sqrt 2); the tool 2 mm off in y."""
    t = np.linspace(0.0, 1.0, N)
    r = hand_run(e2=0.01 + 0.002 * np.sin(2 * np.pi * t))
    assert value_of(fig("joint error", "mean", 2, 0.0), r) == pytest.approx(0.01, rel=1e-3)
    assert value_of(fig("joint error", "SD", 2, 0.0), r) == pytest.approx(
        0.002 / np.sqrt(2), rel=1e-2)
    assert value_of(fig("task error", "mean", "y", 0.0), r) == pytest.approx(0.002)
    assert value_of(fig("task error", "SD", "y", 0.0), r) == pytest.approx(0.0, abs=1e-12)


def test_each_joints_figures_carry_its_joints_unit():
    """The variant's joint 2 is the slider: its error in m and its force in N; the
    revolute joints in rad and N m; every task figure in m."""
    kinds = sp.load_robot("rprr").joint_units
    for f in published.figures():
        if f.kind == "joint error":
            assert f.unit == kinds[f.index - 1], f
        elif f.kind == "torque":
            assert f.unit == ("N" if kinds[f.index - 1] == "m" else "N m"), f
        else:
            assert f.unit == "m", f


def _cause(f, run, closed=None, sibling=None):
    runs = {(f.trajectory, f.controller): run}
    if sibling is not None:
        runs[(reproduction.SIBLING[f.trajectory], f.controller)] = sibling
    cf = {} if closed is None else {(f.trajectory, f.controller): closed}
    return classify(f, runs, runs, cf)


#: A published value p above ours is close while p - ours <= TOLERANCE p, up to
#: ours / (1 - TOLERANCE).
EDGE = 1 / (1 - TOLERANCE)


@pytest.mark.parametrize("factor, cause", [(0.998 * EDGE, CAUSES[0]),
                                           (1.002 * EDGE, CAUSES[5])])
def test_reproduced_just_inside_and_just_outside(run, factor, cause):
    f = fig("torque", "max", 1, 2.0 * factor)
    assert _cause(f, run).cause == cause


@pytest.mark.parametrize("factor, cause", [(1.0, CAUSES[1]), (1.2, CAUSES[5])])
def test_a_task_figure_that_is_the_reference_coordinate(run, factor, cause):
    """The printed x mean equals the mean of x_d (0.3 m): a post-processing error; 20 %
    away from it: nothing explains it."""
    f = fig("task error", "mean", "x", 0.3 * factor)
    assert _cause(f, run).cause == cause


def test_the_studys_model_explains_what_the_closed_form_plant_gives(run):
    other = hand_run(u1=np.full(N, 7.0))
    f = fig("torque", "max", 1, 7.0)
    assert _cause(f, run, closed=other).cause == CAUSES[2]
    assert _cause(fig("torque", "max", 1, 7.0 * 1.002 * EDGE), run,
                  closed=other).cause == CAUSES[5]


def test_another_signal_or_the_sibling_path(run):
    assert _cause(fig("torque", "max", 1, 4.0), run).cause == CAUSES[3]  # peak |u|
    assert "peak |u|" in _cause(fig("torque", "max", 1, 4.0), run).detail
    sibling = hand_run(u1=np.full(N, 11.0), trajectory="linear-2")
    row = _cause(fig("torque", "max", 1, 11.0), run, sibling=sibling)
    assert row.cause == CAUSES[3] and "linear-2" in row.detail


@pytest.mark.parametrize("gap, cause", [(0.99 * STUDY_ABS_TOL, CAUSES[4]),
                                        (1.01 * STUDY_ABS_TOL, CAUSES[5])])
def test_not_converged_in_the_study_below_its_abstol(gap, cause):
    """Ours 5 mm mean error on joint 2; a published value AbsTol away (or just more), and
    so more than 5 % away."""
    r = hand_run(e2=0.005)
    f = fig("joint error", "mean", 2, 0.005 + gap)
    assert _cause(f, r).cause == cause


def test_a_torque_is_never_called_not_converged():
    """A 10 mN m torque printed 0.9 mN m higher: within AbsTol, 8 % off, unexplained (the
    solver's tolerance bounds states, not torques)."""
    r = hand_run(u1=np.full(N, 0.01))
    f = fig("torque", "max", 1, 0.01 + 0.9 * STUDY_ABS_TOL)
    assert _cause(f, r).cause == CAUSES[5]


def test_counts_per_cause_and_per_table(run):
    rows = [_cause(fig("torque", "max", 1, 2.0), run),
            _cause(fig("torque", "max", 1, 4.0), run),
            _cause(fig("torque", "max", 1, 99.0), run)]
    c = counts(rows)
    assert (c[CAUSES[0]], c[CAUSES[3]], c[CAUSES[5]]) == (1, 1, 1) and sum(c.values()) == 3
    assert counts(rows, by="joint") == {"1": c}
