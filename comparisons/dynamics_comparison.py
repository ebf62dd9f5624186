"""Variant versus standard dynamics: structure, gravity, workspace maps, singularities, torques.

Runs this report section alone: ``python comparisons/dynamics_comparison.py --out DIR [--quick]``.
The section lives in ``scara_pin/report/sections/dynamics_comparison.py``.
"""

from scara_pin.report.build import section_main

if __name__ == "__main__":
    raise SystemExit(section_main("dynamics_comparison"))
