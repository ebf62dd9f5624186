"""Published equations versus Pinocchio: every entry of M, C and G, with its cause.

Runs this report section alone: ``python comparisons/equations.py --out DIR [--quick]``.
The section lives in ``scara_pin/report/sections/equations.py``.
"""

from scara_pin.report.build import section_main

if __name__ == "__main__":
    raise SystemExit(section_main("equations"))
