"""Gains a digital controller can run: zero-order hold at 1 and 4 kHz, two robots, every
registered controller.

Runs this report section alone: ``python comparisons/digital.py --out DIR [--quick]``.
The section lives in ``scara_pin/report/sections/digital.py``.
"""

from scara_pin.report.build import section_main

if __name__ == "__main__":
    raise SystemExit(section_main("digital"))
