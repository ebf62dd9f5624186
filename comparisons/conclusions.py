"""Conclusions: variant or standard, for what; which controller, at what cost (from the tables).

Runs this report section alone: ``python comparisons/conclusions.py --out DIR [--quick]``.
The section lives in ``scara_pin/report/sections/conclusions.py``.
"""

from scara_pin.report.build import section_main

if __name__ == "__main__":
    raise SystemExit(section_main("conclusions"))
