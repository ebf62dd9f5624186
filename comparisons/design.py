"""Design studies: motors for a cycle, where the variant wins, the built robot's
parameters identified from data.

Runs this report section alone: ``python comparisons/design.py --out DIR [--quick]``.
The section lives in ``scara_pin/report/sections/design.py``.
"""

from scara_pin.report.build import section_main

if __name__ == "__main__":
    raise SystemExit(section_main("design"))
