"""The report's sections, one module each (``build(ctx) -> Section``), in the package so
that the report builds from an installed wheel; ``comparisons/<key>.py`` runs one alone."""
