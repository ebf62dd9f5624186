"""Fixed-step schemes: convergence order, stability limit, divergence errors."""

import math

import numpy as np
import pytest

from scara_pin.integrators import (
    DivergenceError,
    integrate_fixed,
    rk4_amplification,
    rk4_max_stable_step,
    stepper,
)

OMEGA = 3.0


def oscillator(t, y):
    return np.array([y[1], -OMEGA**2 * y[0]])


def oscillator_jac(t, y):
    return np.array([[0.0, 1.0], [-OMEGA**2, 0.0]])


def damped_nonlinear(t, y):
    """y' = -y^2 + cos(t): non-autonomous and nonlinear."""
    return np.array([-y[0] ** 2 + np.cos(t)])


def damped_nonlinear_jac(t, y):
    return np.array([[-2 * y[0]]])


def damped_nonlinear_dfdt(t, y):
    return np.array([-np.sin(t)])


def final_error(method, f, jac, y0, exact, h, T, dfdt=None):
    n = int(round(T / h))
    _, Y = integrate_fixed(stepper(method, f, jac, dfdt), 0.0, y0, h, n)
    return np.abs(Y[-1] - exact).max()


@pytest.mark.parametrize("method, order", [("rk4", 4), ("ros2", 2)])
def test_convergence_order_on_the_harmonic_oscillator(method, order):
    y0 = np.array([1.0, 0.0])
    T = 2.0
    exact = np.array([np.cos(OMEGA * T), -OMEGA * np.sin(OMEGA * T)])
    errs = [final_error(method, oscillator, oscillator_jac, y0, exact, h, T)
            for h in (0.02, 0.01, 0.005)]
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    np.testing.assert_allclose(rates, order, atol=0.15)


@pytest.mark.parametrize("method, order", [("rk4", 4), ("ros2", 2)])
def test_convergence_order_nonautonomous(method, order):
    y0 = np.array([0.5])
    T = 1.0
    fine = final_error("rk4", damped_nonlinear, damped_nonlinear_jac, y0, 0.0, 1e-4, T)
    _, Y = integrate_fixed(stepper("rk4", damped_nonlinear), 0.0, y0, 1e-4, 10000)
    exact = Y[-1]
    assert fine == pytest.approx(abs(exact[0]))
    errs = [final_error(method, damped_nonlinear, damped_nonlinear_jac, y0, exact, h, T,
                        damped_nonlinear_dfdt) for h in (0.04, 0.02, 0.01)]
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    np.testing.assert_allclose(rates, order, atol=0.2)


def test_rk4_stability_limit_on_the_real_axis():
    h = rk4_max_stable_step(np.array([-1.0e6]))
    assert h * 1e6 == pytest.approx(2.7853, abs=1e-3)
    assert rk4_amplification(np.array([-2.7853]))[0] <= 1.0 + 1e-3
    assert math.isinf(rk4_max_stable_step(np.array([0.0, 0.0])))


def test_ros2_is_stable_where_rk4_diverges():
    lam = -1e7

    def f(t, y):
        return lam * (y - np.cos(t))

    def jac(t, y):
        return np.array([[lam]])

    def dfdt(t, y):
        return np.array([lam * np.sin(t)])

    _, Y = integrate_fixed(stepper("ros2", f, jac, dfdt), 0.0, np.array([1.0]), 5e-4, 400)
    # y = cos t + O(1/lambda) after the initial layer
    assert abs(Y[-1, 0] - np.cos(0.2)) < 1e-6
    # without f_t the stiff limit lags the driving term: an O(h) error
    _, Y = integrate_fixed(stepper("ros2", f, jac), 0.0, np.array([1.0]), 5e-4, 400)
    assert abs(Y[-1, 0] - np.cos(0.2)) > 1e-5
    with pytest.raises(DivergenceError, match=r"diverged at t = .* s: x = "):
        integrate_fixed(stepper("rk4", f), 0.0, np.array([1.0]), 5e-4, 400, names=["x"])


def test_unknown_method():
    with pytest.raises(ValueError, match="unknown integrator"):
        stepper("euler", oscillator)
