"""The comparison report: its build, the typed records sections hand on, the one plant
of sections 7-10, the study's run set, rendering (Markdown, HTML), verdicts computed
from tables, and one module per section (none imports another)."""
