"""Variant versus standard with gains designed for each robot by one rule, every registered
controller.

Runs this report section alone: ``python comparisons/fair.py --out DIR [--quick]``.
The section lives in ``scara_pin/report/sections/fair.py``.
"""

from scara_pin.report.build import section_main

if __name__ == "__main__":
    raise SystemExit(section_main("fair"))
