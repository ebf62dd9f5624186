"""Dynamics terms checked against each other, finite differences and hand-derived forms."""

import threading

import numpy as np
import pinocchio as pin
import pytest

import scara_pin as sp
from scara_pin.model.robot import example_robot_data_dir

from .conftest import random_states

N = 40


def test_mass_matrix_symmetric_positive_definite(robot, rng):
    q, _ = random_states(robot, rng, N)
    M = sp.mass_matrix(robot, q)
    np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), atol=0)
    assert np.all(np.linalg.eigvalsh(M) > 0)


def test_C_dq_equals_rnea_minus_gravity(robot, rng):
    q, dq = random_states(robot, rng, N)
    C = sp.coriolis_matrix(robot, q, dq)
    lhs = np.einsum("nij,nj->ni", C, dq)
    rhs = sp.inverse_dynamics(robot, q, dq, np.zeros_like(q)) - sp.gravity(robot, q)
    np.testing.assert_allclose(lhs, rhs, atol=1e-12)
    np.testing.assert_allclose(sp.nonlinear_effects(robot, q, dq), rhs + sp.gravity(robot, q),
                               atol=1e-12)


def test_Mdot_minus_2C_is_skew(robot, rng):
    q, dq = random_states(robot, rng, N)
    h = 1e-6
    for qi, dqi in zip(q, dq, strict=True):
        Mdot = (sp.mass_matrix(robot, qi + h * dqi) - sp.mass_matrix(robot, qi - h * dqi)) / (2 * h)
        S = Mdot - 2 * sp.coriolis_matrix(robot, qi, dqi)
        np.testing.assert_allclose(S, -S.T, atol=1e-8)


def test_forward_inverse_dynamics_round_trip(robot, rng):
    q, dq = random_states(robot, rng, N)
    tau = rng.uniform(-20, 20, size=q.shape)
    ddq = sp.forward_dynamics(robot, q, dq, tau)
    M, C, G = sp.mcg(robot, q, dq)
    back = np.einsum("nij,nj->ni", M, ddq) + np.einsum("nij,nj->ni", C, dq) + G
    np.testing.assert_allclose(back, tau, atol=1e-10)


def test_prismatic_gravity_is_g_times_lifted_mass(rprr, rrpr, rng):
    q, _ = random_states(rprr, rng, 10)
    # variant: the slider lifts slider + forearm + tool = 2 + 4 + 2 kg
    G = sp.gravity(rprr, q)
    np.testing.assert_allclose(G[:, 1], 8.0 * 9.81, rtol=1e-14)
    np.testing.assert_allclose(G[:, [0, 2, 3]], 0.0, atol=1e-12)
    # standard: the slider lifts slider + tool = 2 + 2 kg
    G = sp.gravity(rrpr, q)
    np.testing.assert_allclose(G[:, 2], 4.0 * 9.81, rtol=1e-14)
    np.testing.assert_allclose(G[:, [0, 1, 3]], 0.0, atol=1e-12)


def _hand_derived(name, q):
    """Lagrangian of the planar part, derived by hand from the parts' COM positions.

    Arm COM at a1 = 0.125 from axis 1, forearm COM at a = 0.125 from the elbow axis,
    slider and tool on their axes. With c = cos(elbow):
      rprr: slider on the arm tip (mass mS with the elbow), forearm after the elbow,
            tool at the forearm tip.
        M11 = sum(I) + mA a1^2 + (mS + mF + mT) L1^2 + mF a^2 + mT L3^2 + 2 c L1 (mF a + mT L3)
        M13 = IF + IT + mF a^2 + mT L3^2 + c L1 (mF a + mT L3),  M33 = IF + IT + mF a^2 + mT L3^2
        M22 = mS + mF + mT,  M14 = M34 = M44 = IT
      rrpr: forearm after the elbow, slider and tool at the forearm tip.
        M11 = sum(I) + mA a1^2 + (mF + mS + mT) L1^2 + mF a^2 + (mS + mT) L2^2
              + 2 c L1 (mF a + (mS + mT) L2)
        M12 = IF + IS + IT + mF a^2 + (mS + mT) L2^2 + c L1 (mF a + (mS + mT) L2)
        M22 = IF + IS + IT + mF a^2 + (mS + mT) L2^2,  M33 = mS + mT,  M14 = M24 = M44 = IT
    """
    mA, mS, mF, mT = 4.0, 2.0, 4.0, 2.0
    IA, IS, IF, IT = 0.002, 0.0002, 0.002, 0.0002
    L1 = L2 = 0.25
    a1 = a = 0.125
    M = np.zeros((4, 4))
    if name == "rprr":
        c = np.cos(q[2])
        k = L1 * (mF * a + mT * L2)
        M[0, 0] = IA + IS + IF + IT + mA * a1**2 + (mS + mF + mT) * L1**2 + mF * a**2 \
            + mT * L2**2 + 2 * c * k
        M[0, 2] = M[2, 0] = IF + IT + mF * a**2 + mT * L2**2 + c * k
        M[2, 2] = IF + IT + mF * a**2 + mT * L2**2
        M[1, 1] = mS + mF + mT
        M[0, 3] = M[3, 0] = M[2, 3] = M[3, 2] = M[3, 3] = IT
    else:
        c = np.cos(q[1])
        k = L1 * (mF * a + (mS + mT) * L2)
        M[0, 0] = IA + IS + IF + IT + mA * a1**2 + (mF + mS + mT) * L1**2 + mF * a**2 \
            + (mS + mT) * L2**2 + 2 * c * k
        M[0, 1] = M[1, 0] = IF + IS + IT + mF * a**2 + (mS + mT) * L2**2 + c * k
        M[1, 1] = IF + IS + IT + mF * a**2 + (mS + mT) * L2**2
        M[2, 2] = mS + mT
        M[0, 3] = M[3, 0] = M[1, 3] = M[3, 1] = M[3, 3] = IT
    return M


def test_mass_matrix_against_hand_derived_closed_form(robot, rng):
    q, _ = random_states(robot, rng, N)
    for qi in q:
        np.testing.assert_allclose(sp.mass_matrix(robot, qi), _hand_derived(robot.name, qi),
                                   atol=1e-14)


def test_kinetic_energy_from_com_velocities(robot, rng):
    """T = 1/2 dq^T M dq equals sum(1/2 m |v_com|^2 + 1/2 Izz w^2), v_com by differentiating
    hand-written COM positions numerically: independent of both Pinocchio and M."""
    q, dq = random_states(robot, rng, 10)
    e = robot.elbow_index

    def coms(qi):
        t1, te = qi[0], qi[e]
        elbow = 0.25 * np.array([np.cos(t1), np.sin(t1)])
        u = np.array([np.cos(t1 + te), np.sin(t1 + te)])
        return {"arm": 0.5 * elbow, "slider": elbow if robot.name == "rprr" else elbow + 0.25 * u,
                "forearm": elbow + 0.125 * u, "tool": elbow + 0.25 * u}

    mass = {"arm": 4.0, "slider": 2.0, "forearm": 4.0, "tool": 2.0}
    izz = {"arm": 0.002, "slider": 0.0002, "forearm": 0.002, "tool": 0.0002}
    k = robot.prismatic_index
    for qi, dqi in zip(q, dq, strict=True):
        h = 1e-6
        cp, cm = coms(qi + h * dqi), coms(qi - h * dqi)
        w1, we, w4 = dqi[0], dqi[0] + dqi[e], dqi[0] + dqi[e] + dqi[3]
        omega = {"arm": w1, "slider": w1 if robot.name == "rprr" else we, "forearm": we,
                 "tool": w4}
        lifted = {"rprr": ("slider", "forearm", "tool"), "rrpr": ("slider", "tool")}[robot.name]
        T = 0.0
        for part in mass:
            v = (cp[part] - cm[part]) / (2 * h)
            vz = dqi[k] if part in lifted else 0.0
            T += 0.5 * mass[part] * (v @ v + vz**2) + 0.5 * izz[part] * omega[part] ** 2
        assert 0.5 * dqi @ sp.mass_matrix(robot, qi) @ dqi == pytest.approx(T, rel=1e-8)


def test_batch_equals_single(robot, rng):
    q, dq = random_states(robot, rng, 5)
    M, C, G = sp.mcg(robot, q, dq)
    for i in range(5):
        np.testing.assert_array_equal(M[i], sp.mass_matrix(robot, q[i]))
        np.testing.assert_array_equal(C[i], sp.coriolis_matrix(robot, q[i], dq[i]))
        np.testing.assert_array_equal(G[i], sp.gravity(robot, q[i]))


def test_results_are_not_views_into_data(robot):
    M0 = sp.mass_matrix(robot, np.zeros(4))
    kept = M0.copy()
    sp.mass_matrix(robot, np.ones(4))
    np.testing.assert_array_equal(M0, kept)
    first = sp.aba_derivatives(robot, np.zeros(4), np.zeros(4), np.ones(4))
    kept = [a.copy() for a in first]
    sp.aba_derivatives(robot, np.ones(4), np.ones(4), -np.ones(4))
    for a, b in zip(first, kept, strict=True):
        np.testing.assert_array_equal(a, b)


def test_unchecked_calls_equal_the_checked_ones(robot, rng):
    q, dq = random_states(robot, rng, 1)
    np.testing.assert_array_equal(sp.mass_matrix(robot, q[0], check=False),
                                  sp.mass_matrix(robot, q[0]))
    np.testing.assert_array_equal(sp.coriolis_matrix(robot, q[0], dq[0], check=False),
                                  sp.coriolis_matrix(robot, q[0], dq[0]))
    np.testing.assert_array_equal(sp.gravity(robot, q[0], check=False), sp.gravity(robot, q[0]))


def test_aba_derivatives_against_finite_differences(robot, rng):
    q, dq = random_states(robot, rng, 3)
    tau = rng.uniform(-5, 5, size=q.shape)
    h = 1e-6
    for qi, dqi, ti in zip(q, dq, tau, strict=True):
        dq_, dv_, minv = sp.aba_derivatives(robot, qi, dqi, ti)
        np.testing.assert_allclose(minv, np.linalg.inv(sp.mass_matrix(robot, qi)), rtol=1e-10)
        for j in range(4):
            e = np.zeros(4)
            e[j] = h
            fq = (sp.forward_dynamics(robot, qi + e, dqi, ti)
                  - sp.forward_dynamics(robot, qi - e, dqi, ti)) / (2 * h)
            fv = (sp.forward_dynamics(robot, qi, dqi + e, ti)
                  - sp.forward_dynamics(robot, qi, dqi - e, ti)) / (2 * h)
            np.testing.assert_allclose(dq_[:, j], fq, atol=1e-5 * (1 + np.abs(fq).max()))
            np.testing.assert_allclose(dv_[:, j], fv, atol=1e-5 * (1 + np.abs(fv).max()))


@pytest.mark.parametrize("name", ["double_pendulum.urdf", "double_pendulum_simple.urdf"])
def test_generic_urdf_from_example_robot_data(name, rng):
    path = example_robot_data_dir() / "double_pendulum_description" / "urdf" / name
    robot = sp.load_robot(path)
    assert robot.nq == 2 and robot.joint_kinds == ("revolute", "revolute")
    q, dq = random_states(robot, rng, 10)
    M, C, G = sp.mcg(robot, q, dq)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", C, dq),
                               sp.nonlinear_effects(robot, q, dq) - G, atol=1e-12)
    # G = dV/dq, V from Pinocchio's potential energy, by central differences
    h = 1e-6
    for qi, gi in zip(q, G, strict=True):
        grad = []
        for j in range(2):
            e = np.zeros(2)
            e[j] = h
            vp = pin.computePotentialEnergy(robot.model, robot.data, qi + e)
            vm = pin.computePotentialEnergy(robot.model, robot.data, qi - e)
            grad.append((vp - vm) / (2 * h))
        np.testing.assert_allclose(gi, grad, atol=1e-7)


def test_bad_input_is_refused(rprr):
    with pytest.raises(sp.ScaraPinError, match=r"shape \(4,\) or \(N, 4\)"):
        sp.mass_matrix(rprr, np.zeros(3))
    with pytest.raises(sp.ScaraPinError, match="NaN"):
        sp.gravity(rprr, [0, np.nan, 0, 0])
    with pytest.raises(sp.ScaraPinError, match="NaN"):
        sp.mcg(rprr, np.zeros((3, 4)), np.full((3, 4), np.inf))
    with pytest.raises(sp.ScaraPinError, match="same shape"):
        sp.coriolis_matrix(rprr, np.zeros((3, 4)), np.zeros(4))
    with pytest.raises(sp.ScaraPinError, match="unknown robot"):
        sp.load_robot("scara")


def test_each_thread_computes_in_its_own_pinocchio_data(rprr):
    """Robot holds no shared mutable Data: two threads evaluating M at different
    configurations at once get each their own Data and the serial answers."""
    rng = np.random.default_rng(0)
    qs = [rng.uniform(-1, 1, (200, 4)) for _ in range(2)]
    expected = [[sp.mass_matrix(rprr, q) for q in batch] for batch in qs]
    got, datas = [None, None], [None, None]

    def work(k):
        datas[k] = rprr.data
        got[k] = [sp.mass_matrix(rprr, q) for q in qs[k] for _ in range(5)][::5]

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert datas[0] is not datas[1] and rprr.data is not datas[0]
    for k in range(2):
        np.testing.assert_array_equal(np.array(got[k]), np.array(expected[k]))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_the_fast_path_refuses_a_non_finite_float64_vector(rprr, bad):
    """A float64 array of the right shape takes the fast path; it checks finiteness too."""
    q = np.array([0.1, bad, 0.2, 0.3])
    for fn in (lambda: sp.mass_matrix(rprr, q), lambda: sp.gravity(rprr, q),
               lambda: sp.coriolis_matrix(rprr, q, np.zeros(4)),
               lambda: sp.coriolis_matrix(rprr, np.zeros(4), q)):
        with pytest.raises(sp.ScaraPinError, match="NaN|inf|finite"):
            fn()
