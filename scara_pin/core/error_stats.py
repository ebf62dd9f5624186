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


def distance_rms(err: np.ndarray) -> float:
    """sqrt(mean_t ||err_t||^2) of ``err`` (N, 3) [its unit]: the RMS of the distance."""
    return float(np.sqrt((err**2).sum(axis=1).mean()))


__all__ = ["distance_rms", "error_stats"]
