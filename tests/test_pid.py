"""PID with anti-windup (scara_pin/control/pid.py): the law and its partials by hand, the
steady state under gravity by a force balance (PD sags by G / Kp, PID removes it, a clamp
below G leaves (G - I_max) / Kp), and the law running where every controller runs:
simulate, the CLI, a sweep's gain_scale, tune and the report's controller sections."""

import json

import numpy as np
import pytest

import scara_pin as sp
from scara_pin.cli import main
from scara_pin.control import evaluate
from scara_pin.control.pid import PARAMETERS

G1 = sp.Gains(kp=[100.0], kd=[10.0], ks=[0.0], lam=[0.0], phi=1.0, sigma=0.0,
              extra={"ki": [50.0], "i_max": [2.0]})


@pytest.mark.parametrize("e, de, x, u, dxdt", [
    (0.1, -0.2, 0.01, 100 * 0.1 + 10 * -0.2 + 50 * 0.01, 0.1),  # inside the clamp
    (0.1, 0.0, 0.05, 10.0 + 2.5, 0.0),  # Ki x = 2.5 >= 2 and e > 0: held
    (-0.1, 0.0, 0.05, -10.0 + 2.5, -0.1),  # at the clamp, e < 0 unwinds it
    (-0.1, 0.0, -0.05, -10.0 - 2.5, 0.0),  # held at the lower clamp
])
def test_the_law_and_its_integral_by_hand(e, de, x, u, dxdt):
    out = evaluate("pid", G1, [e], [de], [x])
    assert out["u"][0] == pytest.approx(u)
    assert out["dx_dt"][0] == pytest.approx(dxdt)
    assert (out["du_de"][0], out["du_dde"][0], out["du_dx"][0]) == (100.0, 10.0, 50.0)
    assert out["dxdot_de"][0] == (0.0 if dxdt == 0.0 else 1.0)


def test_the_default_parameters_follow_their_rules():
    g = sp.THESIS_GAINS
    ki, i_max = (p.default(g) for p in PARAMETERS)
    np.testing.assert_allclose(ki, g.kp**2 / (10 * g.kd))
    np.testing.assert_allclose(i_max, 0.05 * g.kp)
    assert [p.units for p in PARAMETERS] == [("N m/(rad s)", "N/(m s)"), ("N m", "N")]


def _held(controller, extra=None):
    """rprr held still at q0 for 3 s without friction: the lift's error at the end [m]."""
    robot = sp.load_robot("rprr")
    q0 = np.array([0.3, 0.1, 0.5, 0.0])
    g = sp.Gains(kp=[2000.0, 2500.0, 1000.0, 500.0], kd=[200.0, 200.0, 100.0, 50.0],
                 ks=[0.0] * 4, lam=[0.0] * 4, phi=1.0, sigma=0.0, name="hold",
                 extra=extra or {})
    run = sp.simulate(robot, sp.joint_trajectory(q0, q0, duration=3.0), controller, gains=g,
                      friction="none", t_end=3.0)
    return float((run.q_ref - run.q)[-1, 1]), float(sp.gravity(robot, q0)[1])


def test_pd_sags_by_g_over_kp_and_pid_removes_it_up_to_its_clamp():
    """At rest the lift's force balance is Kp e + Ki x = G (G by Pinocchio's RNEA): PD
    leaves e = G / Kp; PID's integral supplies G (e -> 0) unless clamped at I_max < G,
    which leaves e = (G - I_max) / Kp."""
    e_pd, grav = _held("pd")
    assert e_pd == pytest.approx(grav / 2500.0, rel=1e-3)
    big = {"ki": [2000.0, 12500.0, 1000.0, 500.0], "i_max": [1e6] * 4}
    e_pid, _ = _held("pid", big)
    assert abs(e_pid) < 1e-3 * abs(e_pd)
    clamped = {**big, "i_max": [1e6, 0.5 * grav, 1e6, 1e6]}
    e_clamped, _ = _held("pid", clamped)
    assert e_clamped == pytest.approx(0.5 * grav / 2500.0, rel=1e-3)


def test_the_cli_runs_it_and_saves_its_parameters(tmp_path, capsys):
    assert main(["simulate", "--robot", "rprr", "--trajectory", "linear-1", "--controller",
                 "pid", "--t-end", "0.05", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["controller"] == "pid"
    from scara_pin.sweeps.tuning import tune

    res = tune("pid", [sp.RunSpec("rprr", "linear-1", "pid", t_end=0.1)],
                  parameters=["ki"], bounds=(0.5, 2.0), points=2, workers=1)
    assert set(res.best.scales) == {"ki"}
    path = res.best_gains().save(tmp_path / "g.json")
    assert "ki" in json.loads(path.read_text())["extra"]
    assert main(["simulate", "--robot", "rprr", "--trajectory", "linear-1", "--controller",
                 "pid", "--t-end", "0.05", "--gains", str(path)]) == 0


def test_a_sweep_scales_its_integral_gain(tmp_path):
    scenario = sp.parse_scenario({"name": "pid", "base": {"robot": "rprr", "trajectory":
                                                          "linear-1", "t_end": 0.1,
                                                          "controller": "pid"},
                                  "grid": {"gain_scale.ki": [0.5, 2.0]}})
    res = sp.run_sweep(scenario, tmp_path / "o", workers=1, figures=False)
    assert [r["status"] for r in res.records()] == ["ok", "ok"]
    a, b = (r["e_lift_rms"] for r in res.records())
    assert a != b  # the scale reached the law
