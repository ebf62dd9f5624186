"""Any URDF under every registered controller: example-robot-data's UR5 on a joint-space
quintic, with gains placed for it by each controller's rule (sp.default_gains).

Run: python examples/03_your_own_urdf.py   (or pass the path of your own .urdf)
"""

import sys

import numpy as np

import scara_pin as sp

robot = sp.load_robot(sys.argv[1] if len(sys.argv) > 1 else "ur5")
n = robot.nv
q_end = np.linspace(0.4, -0.3, n)
traj = sp.joint_trajectory(np.zeros(n), q_end, duration=1.0)
for controller in sp.CONTROLLERS:
    gains = sp.default_gains(robot, controller, bandwidth_hz=8.0)  # each controller's rule
    run = sp.simulate(robot, traj, controller, gains=gains, t_end=1.5)
    print(f"{controller:16s} final |e| max {np.abs(run.e[-1]).max():.2e} rad, "
          f"peak |u| {np.abs(run.u).max():.1f} N m, {run.info.steps} steps in "
          f"{run.info.wall_time_s:.2f} s")
