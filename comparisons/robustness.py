"""Robustness: the three controllers with fixed (study) gains under payload and friction changes.

Runs this report section alone: ``python comparisons/robustness.py --out DIR [--quick]``.
The section lives in ``scara_pin/report/sections/robustness.py``.
"""

from scara_pin.report.build import section_main

if __name__ == "__main__":
    raise SystemExit(section_main("robustness"))
