"""The comparison report: its build, rendering (Markdown, HTML), verdicts computed from
tables, and one module per section."""
