"""M, C and G of both SCARAs at one state, and the identity C dq + G = rnea(q, dq, 0).

Run: python examples/01_mcg_both_robots.py
"""

import numpy as np

import scara_pin as sp

q = np.array([0.3, 0.05, 1.1, 0.2])   # rprr: [theta1 rad, d2 m, theta3 rad, theta4 rad]
dq = np.array([0.5, 0.1, -1.0, 2.0])  # [rad/s, m/s, rad/s, rad/s]
for name in ("rprr", "rrpr"):
    robot = sp.load_robot(name)
    qi = q if name == "rprr" else q[[0, 2, 1, 3]]  # rrpr: [theta1, theta2, d3, theta4]
    dqi = dq if name == "rprr" else dq[[0, 2, 1, 3]]
    M = sp.mass_matrix(robot, qi)
    C = sp.coriolis_matrix(robot, qi, dqi)
    G = sp.gravity(robot, qi)
    h = sp.inverse_dynamics(robot, qi, dqi, np.zeros(4))
    assert np.allclose(C @ dqi + G, h, atol=1e-12)
    k = robot.prismatic_index
    print(f"{name}: M11 = {M[0, 0]:.4f} kg m^2, slider mass {M[k, k]:.1f} kg, "
          f"G = {np.round(G, 3).tolist()} [N m, N]")
