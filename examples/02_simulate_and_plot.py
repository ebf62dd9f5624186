"""One study run, its metrics, and a figure of it.

Run: python examples/02_simulate_and_plot.py [OUT.png]
"""

import sys

import scara_pin as sp
from scara_pin.metrics.tracking import contour_error, joint_error

run = sp.simulate("rprr", "circle-2", "apd-smc", conventions="published")
print(run)
print("mean joint errors [rad, m, rad, rad]:", joint_error(run)["mean"])
print(f"mean contour error: {contour_error(run)['mean']:.3e} m")
fig = run.plot()
out = sys.argv[1] if len(sys.argv) > 1 else "simulation.png"
fig.savefig(out, dpi=90)
print("figure written to", out)
