"""Rules pinned against values found by hand, on both sides of each boundary: the cycle's
geometry, RK4's stability bound on the imaginary axis, the stability scan's
configurations and the order of its poles, the combined uncertainty of a verdict, and the
held torque of sampled-data control."""

import math

import numpy as np
import pytest

import scara_pin as sp
from scara_pin.core.document import Table
from scara_pin.design.stability import configurations
from scara_pin.engine.integrators import rk4_max_stable_step
from scara_pin.motion.cycle import ACROSS, BLEND_RADIUS, PLACEMENTS, RISE, Z_LOW, cycle_points
from scara_pin.report import verdicts


@pytest.mark.parametrize("placement", list(PLACEMENTS))
def test_the_cycle_is_a_centred_segment_up_across_and_down(placement):
    """The path: up RISE at y = -ACROSS/2, across at the top, down at y = +ACROSS/2, all at
    x = the placement's distance, corners blended with BLEND_RADIUS (by hand)."""
    p = cycle_points(placement)
    assert np.allclose(p[:, 0], PLACEMENTS[placement])
    np.testing.assert_allclose(p[0], [PLACEMENTS[placement], -ACROSS / 2, Z_LOW], atol=1e-15)
    np.testing.assert_allclose(p[-1], [PLACEMENTS[placement], ACROSS / 2, Z_LOW], atol=1e-15)
    assert p[:, 1].min() == pytest.approx(-ACROSS / 2) and p[:, 1].max() == pytest.approx(
        ACROSS / 2)
    assert p[:, 2].max() == pytest.approx(Z_LOW + RISE)
    # the length by hand: two straight rises, one crossing, two quarter arcs
    length = np.linalg.norm(np.diff(p, axis=0), axis=1).sum()
    exact = 2 * (RISE - BLEND_RADIUS) + (ACROSS - 2 * BLEND_RADIUS) + np.pi * BLEND_RADIUS
    assert length == pytest.approx(exact, rel=1e-3)


def test_rk4_on_the_imaginary_axis_is_stable_up_to_two_root_two():
    """|R(i y)| <= 1 for |y| <= 2 sqrt(2) (RK4's stability interval on the imaginary axis):
    an undamped mode of frequency w allows h up to 2 sqrt(2) / w, not more."""
    w = 1000.0
    h = rk4_max_stable_step(np.array([1j * w, -1j * w]))
    assert h == pytest.approx(2 * math.sqrt(2) / w, rel=1e-6)
    # a damped mode of the same size allows a little less on the real axis: 2.785 / |lambda|
    assert rk4_max_stable_step(np.array([-w])) == pytest.approx(2.785293563 / w, rel=1e-6)


def test_the_scan_holds_each_joints_range_ends_and_the_poles_come_worst_first():
    robot = sp.load_robot("rrpr", actuators="servo-400-200-100")
    qs = configurations(robot, 16)
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    for j in range(4):
        assert np.any(np.isclose(qs[:, j], lo[j])) and np.any(np.isclose(qs[:, j], hi[j]))
    assert np.any(np.all(np.isclose(qs[:, [1]], 0.0), axis=1))  # the elbow at full reach
    g = sp.design_gains(robot, control_rate=4000.0)
    p = sp.closed_loop_poles(robot, g, "pd", qs[3], control_rate=4000.0)
    assert np.all(np.diff(np.abs(p)) <= 1e-12)  # |z| decreasing: the worst first
    s = sp.closed_loop_poles(robot, g, "pd", qs[3])
    assert np.all(np.diff(s.real) <= 1e-9)  # Re s decreasing


def _pair(a: float, b: float, ua: float, ub: float) -> Table:
    rows = [["rprr", a], ["rrpr", b]]
    fine = [["rprr", a + ua], ["rrpr", b + ub]]  # the dt rows: the change is the uncertainty
    return Table("t", ["robot", verdicts.RMS], fine, units=[None, "m"], fine=rows)


@pytest.mark.parametrize("gap, expected", [(0.0029, "tie"), (0.0031, "a")])
def test_a_margin_is_held_against_the_sum_of_both_uncertainties(gap, expected):
    """Uncertainties 0.001 and 0.002: a gap of 0.0029 is a tie (it is more than either, less
    than their sum), 0.0031 a win."""
    t = _pair(1.0, 1.0 + gap, 0.001, 0.002)
    assert verdicts.decide(t, verdicts.RMS, {"robot": "rprr"}, {"robot": "rrpr"}) == expected


def test_the_held_torque_is_the_laws_output_at_the_instant_without_the_friction():
    """Sampled-data PD at 1 kHz with friction: the recorded u over each hold equals the law
    at the sample's measured state, by hand (Kp e + Kd de), and friction is not in it."""
    g = sp.design_gains(sp.load_robot("rprr"), bandwidth_hz=2.0)
    r = sp.simulate("rprr", "linear-1", "pd", control_rate=1000.0, dt=2.5e-4, t_end=0.05,
                    gains=g, warn=False)
    e, de = r.q_ref - r.q, r.dq_ref - r.dq
    # the control instants (every 4th stored sample; the last sample, at t_end, shows the
    # hold of the instant before it: no instant is taken at the end)
    at = np.arange(0, len(r.t) - 1, 4)
    np.testing.assert_allclose(r.u[at], g.kp * e[at] + g.kd * de[at], rtol=1e-9, atol=1e-9)
    between = at[:-1] + 2
    np.testing.assert_array_equal(r.u[between], r.u[at[:-1]])  # held over the interval
    assert np.abs(r.friction).max() > 1.0  # friction acts, and is not in u


class _Spectrum:
    """A loop whose closed-loop Jacobian is a given matrix (for rk4_substeps)."""

    def __init__(self, J):
        self.J = np.asarray(J, dtype=float)

    def jacobian(self, t, y):
        return self.J


def test_every_field_of_the_rk4_step_check_by_hand():
    """An undamped mode of w = 1000 rad/s (eigenvalues +-1000 j) beside a damped one of
    -400 1/s: the fastest is the undamped pair (|lambda| = 1000); the stable step is
    0.9 x 2 sqrt(2) / 1000 s; dt = 5 ms needs ceil(5e-3 / that) substeps; past the limit,
    the message names the step needed."""
    from scara_pin.core.errors import ScaraPinError
    from scara_pin.engine.integrators import rk4_substeps
    w = 1000.0
    J = np.array([[0.0, 1.0, 0.0], [-w * w, 0.0, 0.0], [0.0, 0.0, -400.0]])
    check = rk4_substeps(_Spectrum(J), np.zeros(3), 5e-3, 10)
    h = 0.9 * 2 * math.sqrt(2) / w
    assert abs(check.fastest_eigenvalue) == pytest.approx(w)
    assert check.fastest_eigenvalue.real == pytest.approx(0.0, abs=1e-9)
    assert check.max_stable_step == pytest.approx(h, rel=1e-6)
    assert check.substeps == math.ceil(5e-3 / h) == 2
    d = check.as_dict()
    assert d["max_stable_step_s"] == pytest.approx(h, rel=1e-6) and d["substeps"] == 2
    with pytest.raises(ScaraPinError, match=r"RK4 needs dt <= 0\.0025"):
        rk4_substeps(_Spectrum(J), np.zeros(3), 5e-3, 1)
