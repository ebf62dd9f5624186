"""Outputs a person reads: figures (matplotlib, imported lazily), the report and views."""
