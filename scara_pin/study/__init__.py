"""The source study: its closed forms checked against Pinocchio, its published tables and
their reproduction."""
