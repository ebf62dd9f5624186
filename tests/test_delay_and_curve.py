"""The computation delay (engine, closed-loop poles, gain rule) and the actuators'
torque-speed curve as the engine's clamp, each against something independent: the
engine's own free response, a scalar recurrence, Actuator.torque_available and
finite differences."""

import subprocess
import sys

import numpy as np
import pytest

import scara_pin as sp
from scara_pin.control.controller import Controller, torque_curve
from scara_pin.core.errors import ScaraPinError
from scara_pin.design.gain_rule import GAIN_MARGIN, derivative_limit
from scara_pin.design.stability import closed_loop_poles
from scara_pin.dynamics.friction import Friction
from scara_pin.dynamics.plant import PinocchioPlant
from scara_pin.engine.fixed_step import Engine
from scara_pin.sim.spec import RunSpec

SET = "servo-400-200-100"
RATE = 4000.0
Q = np.array([0.3, 0.1, 1.2, 0.5])


class HeldTable:
    """q_ref held at q (zero velocity and rates), long enough for a run, and the same at
    any t (for rhs and jacobian)."""

    def __init__(self, q, n_t=4002):
        self.q = np.asarray(q, float)
        z = np.zeros((n_t, self.q.size))
        self.h = 1.0 / RATE
        self.right = self.left = (np.tile(self.q, (n_t, 1)), z, z, z)

    def __call__(self, t, side=1):
        z = np.zeros(self.q.size)
        return self.q, z, z, z


@pytest.fixture(scope="module")
def actuated():
    return sp.load_robot("rprr", actuators=SET)


def _growth(robot, gains, controller, delay, q=Q, samples=70):
    """The free response's growth per control sample, from the engine itself: a 1e-13 rad
    offset at rest, held reference, gravity compensated, no friction (Coulomb friction
    would stop it), one
    integration step per sample; the envelope's per-sample ratio (the largest |q - q_ref|
    of the last 10 samples over that of 40 samples before: a window longer than the
    oscillation's period)."""
    ctrl = Controller(controller, gains, model=robot.model)
    table = HeldTable(q)
    engine = Engine(PinocchioPlant(robot), ctrl, Friction("none"), table, n=robot.nv,
                    rates=False)
    y0 = np.concatenate((q, np.zeros(2 * robot.nv)))
    y0[:robot.nv] += 1e-13 * np.array([1.0, -0.7, 0.4, 0.2])
    out = engine.run(y0, 1.0 / RATE, samples, control_every=1, control_delay=delay)
    e = np.linalg.norm(out.Y[:, :robot.nv] - q, axis=1)
    return (e[-10:].max() / e[-50:-40].max()) ** (1 / 40)


@pytest.mark.parametrize("delay", [1, 2])
def test_the_delayed_poles_are_the_engines_own_growth(actuated, delay):
    """With the gains times 4 of the delay-free design (for a plant without friction),
    the delayed loop is unstable; its largest |z| is the rate at which the engine's free
    response, with the same delay, grows per sample (to 2 %)."""
    g = sp.design_gains(actuated, control_rate=RATE, friction=Friction("none"))
    g2 = g.scaled({"kp": 4.0, "kd": 4.0})
    z = np.abs(closed_loop_poles(actuated, g2, "pd-gravity", Q, control_rate=RATE,
                                 control_delay=delay, friction=Friction("none"))).max()
    assert z > 1.05  # unstable with the delay
    assert _growth(actuated, g2, "pd-gravity", delay) == pytest.approx(z, rel=0.02)
    # without the delay the same gains hold
    assert np.abs(closed_loop_poles(actuated, g2, "pd-gravity", Q, control_rate=RATE,
                                    friction=Friction("none"))).max() < 1.0


def test_a_delay_adds_n_poles_per_sample(actuated):
    g = sp.design_gains(actuated, control_rate=RATE)
    for d in (0, 1, 3):
        p = closed_loop_poles(actuated, g, "apd-smc", Q, control_rate=RATE, control_delay=d)
        assert p.shape == (12 + 4 * d,)


def test_the_rule_designs_for_the_delay_it_is_given():
    """The delay-free design's gains times 2 are unstable under a one-sample delay on
    both robots (the issue's 1.136 and 1.046, here on this friction); the design for the
    delay is stable there with its margin, at a lower bandwidth."""
    for name in ("rprr", "rrpr"):
        robot = sp.load_robot(name, actuators=SET)
        free = sp.design_gains(robot, control_rate=RATE)
        delayed = sp.design_gains(robot, control_rate=RATE, control_delay=1)
        twice = {"kp": GAIN_MARGIN, "kd": GAIN_MARGIN, "ks": GAIN_MARGIN,
                 "sigma": GAIN_MARGIN}
        bad = sp.stability_map(robot, free.scaled(twice), "apd-smc", RATE, control_delay=1,
                               n=16)
        good = sp.stability_map(robot, delayed.scaled(twice), "apd-smc", RATE,
                                control_delay=1, n=16)
        assert not bad.stable and good.stable
        assert delayed.lam[0] < free.lam[0]
        assert "1-sample delay" in delayed.name


def _recurrence_grows(D, b, inertia, T, d, steps=4000):
    """The scalar loop v+ = a v + g u_(k-d), u_k = -D v_k, stepped (no roots taken)."""
    a = np.exp(-b * T / inertia)
    g = -np.expm1(-b * T / inertia) / b
    v, u = 1.0, [0.0] * d
    for _ in range(steps):
        u.append(-D * v)
        v = a * v + g * u.pop(0)
    return abs(v) > 1.0


@pytest.mark.parametrize("d", [0, 1, 2, 3])
def test_the_derivative_limit_against_the_stepped_loop(d):
    b, inertia, T = np.array([3.0]), np.array([0.05]), 1e-3
    D = derivative_limit(b, inertia, T, d)[0]
    assert not _recurrence_grows(0.99 * D, 3.0, 0.05, T, d)
    assert _recurrence_grows(1.01 * D, 3.0, 0.05, T, d)
    if d == 1:
        assert D == pytest.approx(3.0 / -np.expm1(-3.0 * T / 0.05))
        assert derivative_limit(np.zeros(1), inertia, T, 1)[0] == pytest.approx(0.05 / T)


def test_the_engine_clamps_along_the_torque_speed_curve(actuated):
    """A saturated command at joint speeds below the knee, on the droop and beyond the top
    speed gives exactly the actuator's torque_available there; and the closed loop's
    Jacobian on the droop agrees with finite differences of the right-hand side."""
    acts = actuated.actuators
    limit = [a.torque_limit for a in acts]
    ctrl = Controller("pd", sp.design_gains(actuated, bandwidth_hz=5.0), limit,
                      torque_curve=torque_curve(acts))
    engine = Engine(PinocchioPlant(actuated), ctrl, Friction("none"), HeldTable(Q), n=4,
                    rates=False)
    top = np.array([a.speed_limit for a in acts])
    for fraction in (0.3, 0.75, 0.9, 1.2):
        dq = -fraction * top  # moving away from a reference far ahead: u saturates
        y = np.concatenate((Q - 1.0, dq, np.zeros(4)))
        u, _ = engine.outputs(np.zeros(1), y[None])
        expected = [a.torque_available(v) for a, v in zip(acts, dq, strict=True)]
        np.testing.assert_allclose(u[0], expected, rtol=1e-12, atol=1e-12)
    y = np.concatenate((Q - 1.0, -0.8 * top, np.zeros(4)))
    J = engine.jacobian(0.0, y)
    h = 1e-7 * np.maximum(np.abs(y), 1.0)
    fd = np.column_stack([(engine.rhs(0.0, y + hk * e) - engine.rhs(0.0, y - hk * e))
                          / (2 * hk) for hk, e in zip(h, np.eye(12), strict=True)])
    np.testing.assert_allclose(J[:8, :8], fd[:8, :8], rtol=1e-5,
                               atol=1e-6 * np.abs(J).max())
    assert np.abs(J[4:8, 4:8]).max() > 0  # the droop's slope is in it


def test_a_run_with_actuators_clamps_along_their_curve():
    """simulate() with an actuator set gives the controller the set's curve; its recorded
    torque never exceeds torque_available at the speed of the same sample."""
    r = sp.simulate("rprr", "linear-1", "pd-smc", actuators=SET, control_rate=RATE,
                    t_end=0.2, warn=False)
    acts = sp.load_robot("rprr", actuators=SET).actuators
    avail = np.column_stack([a.torque_available(r.dq[:, j]) for j, a in enumerate(acts)])
    # a held command carries the sample's limit; the speed moves within one 0.25 ms hold
    assert np.all(np.abs(r.u) <= avail * 1.01 + 1e-9)


def test_a_delay_needs_sampled_control_and_is_checked():
    with pytest.raises(ScaraPinError, match="needs sampled-data control"):
        RunSpec("rprr", "linear-1", "pd", control_delay=1)
    for bad in (-1, 1.5, float("nan"), True):
        with pytest.raises(ScaraPinError, match="control_delay"):
            RunSpec("rprr", "linear-1", "pd", control_rate=RATE, control_delay=bad)
    robot = sp.load_robot("rprr")
    g = sp.design_gains(robot, bandwidth_hz=5.0)
    for bad in (-1, 0.5, float("nan")):
        with pytest.raises(ScaraPinError, match="control_delay"):
            closed_loop_poles(robot, g, "pd", Q, control_rate=RATE, control_delay=bad)
        with pytest.raises(ScaraPinError, match="control_delay"):
            sp.design_gains(robot, control_rate=RATE, control_delay=bad)
    with pytest.raises(ScaraPinError, match="needs sampled-data control"):
        sp.stability_map(robot, g, "pd", None, control_delay=1, n=2)
    spec = RunSpec("rprr", "linear-1", "pd", control_rate=RATE, control_delay=2)
    assert spec.as_dict()["control_delay"] == 2
    assert RunSpec.from_params({"robot": "rprr", "trajectory": "linear-1", "controller": "pd",
                                "control_rate": RATE, "control_delay": 1}).control_delay == 1


def test_the_cli_takes_and_checks_the_delay():
    cmd = [sys.executable, "-m", "scara_pin.cli", "simulate", "--robot", "rprr",
           "--trajectory", "linear-1", "--controller", "pd"]
    for bad in ("-1", "1.5", "nan"):
        out = subprocess.run(cmd + ["--control-delay", bad], capture_output=True, text=True)
        assert out.returncode == 2 and "--control-delay" in out.stderr
        assert "Traceback" not in out.stderr
    out = subprocess.run(cmd + ["--control-delay", "1"], capture_output=True, text=True)
    assert out.returncode == 2 and "give control_rate" in out.stderr


def test_actuators_too_weak_to_hold_the_robot_are_refused_before_any_run():
    """rprr's lift carries the arm and the payload: m g against the 100 W screw's 313.8 N
    peak; 30 kg is too much (one line naming the lift and the force), before a step."""
    robot = sp.load_robot("rprr", actuators=SET, payload=30.0)
    lift = robot.actuators[1].torque_limit
    need = float(sp.gravity(robot, np.zeros(4))[1])
    assert need > lift
    with pytest.raises(ScaraPinError, match=rf"joint 2 \(the lift\) needs {need:.4g} N .*"
                                            rf"{lift:.4g} N"):
        sp.simulate("rprr", "linear-1", "pd", actuators=SET, payload=30.0, t_end=0.01)
    from scara_pin.motion.cycle import cycle_time
    with pytest.raises(ScaraPinError, match=r"joint 3 needs .* to hold the robot at rest"):
        cycle_time("rrpr", payload=30.0)  # the timing's own check, before any timing
    sp.simulate("rprr", "linear-1", "pd", actuators=SET, payload=20.0, t_end=0.002)
