"""The study's experiment, reproduced: variant, 3 controllers x 4 trajectories, published setup.

Runs this report section alone: ``python comparisons/study.py --out DIR [--quick]``.
The section lives in ``scara_pin/report/sections/study.py``.
"""

from scara_pin.report.build import section_main

if __name__ == "__main__":
    raise SystemExit(section_main("study"))
