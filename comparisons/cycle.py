"""Actuators and the standard cycle: which SCARA is faster with real motors, and where.

Runs this report section alone: ``python comparisons/cycle.py --out DIR [--quick]``.
The section lives in ``scara_pin/report/sections/cycle.py``.
"""

from scara_pin.report.build import section_main

if __name__ == "__main__":
    raise SystemExit(section_main("cycle"))
