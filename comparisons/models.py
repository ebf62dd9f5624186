"""Models: the two robots' parameters, DH tables, URDF joint trees and poses.

Runs this report section alone: ``python comparisons/models.py --out DIR [--quick]``.
The section lives in ``scara_pin/report/sections/models.py``.
"""

from scara_pin.report.build import section_main

if __name__ == "__main__":
    raise SystemExit(section_main("models"))
