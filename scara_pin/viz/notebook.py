"""Notebook support: ``sp.show(run)`` plays a run's animation inline. The results,
tables, sweeps and comparisons render themselves as HTML tables (``_repr_html_``)."""

from __future__ import annotations


def show(results, *, spacing: float = 0.6, fps: float = 30.0):
    """Play one run (a SimulationResult) or several side by side in a notebook cell,
    through meshcat's own notebook support (no server is left running, and a notebook
    saved as HTML keeps the animation).

    results : a SimulationResult, or a list of them
    spacing : the distance between robots along y [m]
    fps : frames per second of the animation
    """
    from .scene import render_static  # the viewer stack: meshcat, tornado, zmq (0.4 s)
    return render_static(results, spacing=spacing, fps=fps)


__all__ = ["show"]
