"""A small payload sweep on a local Dask cluster (2 worker processes).

Run: python examples/04_sweep_on_dask.py [OUT_FOLDER]
"""

import sys
import tempfile
from pathlib import Path

from distributed import LocalCluster

from scara_pin.sweeps.sweep import parse_scenario, run_sweep

scenario = parse_scenario({
    "name": "payload-demo",
    "base": {"robot": "rprr", "trajectory": "linear-1", "conventions": "physical",
             "t_end": 0.5},
    "grid": {"controller": ["pd", "pd-gravity", "apd-smc"], "payload": [0.0, 1.0, 2.0]},
})
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp()) / "sweep"
if __name__ == "__main__":
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        results = run_sweep(scenario, out, dask=cluster.scheduler_address, figures=False)
    print(results)
    for rec in results.ok_rows():
        print(f"  {rec['controller']:10s} payload {rec['payload']:.1f} kg: "
              f"lift RMS {rec['e_lift_rms']:.3e} {results.unit('e_lift_rms')}, "
              f"mean contour error {rec['contour_mean']:.3e} m")
    results.plot().savefig(out / "distributions.png")
    print(out / "distributions.png")
