"""Beyond the study: physical conventions, the standard SCARA, contour error, chattering,

Runs this report section alone: ``python comparisons/beyond.py --out DIR [--quick]``.
The section lives in ``scara_pin/report/sections/beyond.py``.
"""

from scara_pin.report.build import section_main

if __name__ == "__main__":
    raise SystemExit(section_main("beyond"))
