"""Record the trajectories of the numpy ROS2/RK4 steps that the compiled engine replaced.

Run once, at commit 420a4ff (the numpy steps, before the engine): ``git checkout
420a4ff && python tests/data/record_engine_reference.py``. Run on a later commit it
records the engine itself, which makes the equality test circular: don't.

It writes ``engine_reference.npz``: for each case, q, dq (and tau_hat) at every 10th
stored sample and at the end. ``tests/test_engine.py`` holds the engine to these.
"""

import json
from pathlib import Path

import numpy as np

from scara_pin.control.controller import THESIS_GAINS

ROBOTS = ("rprr", "rrpr")
TRAJECTORIES = ("linear-1", "linear-2", "circle-1", "circle-2")
CONTROLLERS = ("pd", "pd-smc", "apd-smc")
SLOW = THESIS_GAINS.replace(name="slow", kp=THESIS_GAINS.kp / 100, kd=THESIS_GAINS.kd / 1000,
                            ks=THESIS_GAINS.ks / 10, sigma=20.0)


def cases():
    for conventions in ("published", "physical"):
        for r in ROBOTS:
            for t in TRAJECTORIES:
                for c in CONTROLLERS:
                    yield (f"{conventions}/{r}/{t}/{c}",
                           dict(robot=r, trajectory=t, controller=c, conventions=conventions))
    yield ("rk4/rprr/linear-1/apd-smc", dict(robot="rprr", trajectory="linear-1",
                                             controller="apd-smc", integrator="rk4",
                                             dt=2e-7, t_end=2e-3, rk4_max_substeps=1))
    yield ("rk4-substeps/rrpr/circle-2/pd-smc",
           dict(robot="rrpr", trajectory="circle-2", controller="pd-smc", integrator="rk4",
                dt=1e-5, t_end=2e-3, rk4_max_substeps=200))
    yield ("noise/rprr/circle-2/apd-smc", dict(robot="rprr", trajectory="circle-2",
                                               controller="apd-smc", noise_q=1e-4,
                                               noise_dq=1e-3, seed=7, t_end=0.5))
    yield ("limit/rrpr/linear-2/apd-smc", dict(robot="rrpr", trajectory="linear-2",
                                               controller="apd-smc", torque_limit=30.0,
                                               t_end=0.5))
    yield ("sampled/rprr/linear-1/apd-smc", dict(robot="rprr", trajectory="linear-1",
                                                 controller="apd-smc", gains=SLOW,
                                                 control_rate=1000.0, t_end=0.5,
                                                 noise_q=1e-5, seed=3))
    yield ("payload-published/rrpr/circle-1/pd-smc",
           dict(robot="rrpr", trajectory="circle-1", controller="pd-smc",
                conventions="published", payload=1.5, warn=False))


def main() -> None:
    from scara_pin.simulate import simulate  # the numpy steps' module, at that commit

    out, index = {}, {}
    for name, kw in cases():
        r = simulate(**kw, warn=False) if "warn" not in kw else simulate(**kw)
        idx = np.unique(np.r_[np.arange(0, len(r.t), 10), len(r.t) - 1])
        key = name.replace("/", "__")
        out[f"{key}__idx"] = idx
        out[f"{key}__t"] = r.t[idx]
        out[f"{key}__q"] = r.q[idx]
        out[f"{key}__dq"] = r.dq[idx]
        out[f"{key}__tau_hat"] = r.tau_hat[idx]
        out[f"{key}__u"] = r.u[idx]
        out[f"{key}__n"] = np.array(len(r.t))
        index[key] = {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                      for k, v in kw.items() if k != "gains"}
        if "gains" in kw:
            index[key]["gains"] = "slow"
        print(name, len(r.t))
    out["cases"] = np.array(json.dumps(index))
    np.savez_compressed(Path(__file__).with_name("engine_reference.npz"), **out)


if __name__ == "__main__":
    main()
