"""The statistics of an error signal that every metric and summary uses."""

from __future__ import annotations

import numpy as np


def error_stats(err: np.ndarray) -> dict[str, np.ndarray]:
    """mean, sd (ddof 1), rms and max_abs of ``err`` (N, k) over time, per column."""
    return {
        "mean": err.mean(axis=0),
        "sd": err.std(axis=0, ddof=1),
        "rms": np.sqrt((err**2).mean(axis=0)),
        "max_abs": np.abs(err).max(axis=0),
    }


__all__ = ["error_stats"]
