"""The published closed-form dynamics (:mod:`scara_pin.dynamics.terms.closed_form`) checked
against Pinocchio.

:func:`compare` evaluates a published model and each rung of its error ladder at random
states, verifies that the last rung equals Pinocchio to round-off, and reports, per
matrix entry, the largest published-minus-Pinocchio difference and the ladder steps
responsible for it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.document import Table
from ..core.validation import choice
from ..dynamics.closed_form import MODELS, Step, ladder, published_mcg
from ..dynamics.terms import mcg
from ..model.params import RobotParams, get_preset
from ..model.robot import Robot, load_robot


@dataclass(frozen=True)
class EntryDifference:
    """Largest |published - Pinocchio| of one matrix entry over the samples."""

    matrix: str  #: "M", "C" or "G"
    index: tuple[int, ...]  #: 1-based (row, col) or (row,)
    max_abs: float
    pinocchio_max_abs: float  #: largest |Pinocchio value| of that entry (for scale)
    causes: tuple[str, ...]  #: ladder steps that change this entry


@dataclass(frozen=True)
class Comparison:
    model: str
    n_samples: int
    entries: list[EntryDifference]
    steps: list[Step]
    derived_residual: dict[str, float] = field(default_factory=dict)  #: last rung vs Pinocchio

    def _repr_html_(self) -> str:
        """The entries that disagree, as an HTML table (a notebook shows it)."""
        rows = [[e.matrix, ",".join(map(str, e.index)), e.max_abs, e.pinocchio_max_abs,
                 "; ".join(e.causes)] for e in self.disagreements()]
        return Table(f"compare {self.model}", ["matrix", "entry",
                                               "max |published - Pinocchio|",
                                               "max |Pinocchio|", "causes"], rows,
                     f"{self.model} against Pinocchio over {self.n_samples} states: "
                     f"{len(rows)} of {len(self.entries)} entries disagree (SI units of "
                     "each entry)", fmt="{:.3g}").html()

    def disagreements(self, tol: float = 1e-9) -> list[EntryDifference]:
        """Entries whose published value differs from Pinocchio by more than ``tol``."""
        return [e for e in self.entries if e.max_abs > tol]


def sample_states(robot: Robot, n: int, *, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Random joint states within the limits (|q_rev| <= pi) and |dq| <= 2 (seeded)."""
    rng = np.random.default_rng(seed)
    lo = np.maximum(robot.model.lowerPositionLimit, -np.pi)
    hi = np.minimum(robot.model.upperPositionLimit, np.pi)
    q = rng.uniform(lo, hi, size=(n, robot.nq))
    dq = rng.uniform(-2.0, 2.0, size=(n, robot.nv))
    return q, dq


def compare(model: str, *, params: RobotParams | None = None, n_samples: int = 500,
            seed: int = 0, tol: float = 1e-9) -> Comparison:
    """Evaluate a published model beside Pinocchio over random states.

    Returns, per entry of M, C and G, the largest difference and the ladder steps
    responsible. ``derived_residual`` is the largest difference of the last rung
    (the corrected closed form) from Pinocchio: round-off when every error is found.

    model : the published model, by name (one of :data:`MODELS`)
    params : RobotParams (default: the "thesis" preset)
    n_samples : random states to compare at; seed : their seed
    tol : absolute tolerance below which an entry agrees
    """
    choice(model, MODELS, "published model")
    params = params or get_preset("thesis")
    topology = model.split("-")[0]
    robot = load_robot(topology, params=params)
    q, dq = sample_states(robot, n_samples, seed=seed)
    ref = mcg(robot, q, dq)
    steps = ladder(model, params.gravity)
    rungs = [published_mcg(model, q, dq, params, form=s.form) for s in steps]
    names = ("M", "C", "G")
    entries = []
    for k, name in enumerate(names):
        published, truth = rungs[0][k], ref[k]
        diff = np.abs(published - truth).max(axis=0)
        scale = np.abs(truth).max(axis=0)
        changes = [np.abs(rungs[i][k] - rungs[i - 1][k]).max(axis=0) for i in range(1, len(rungs))]
        for idx in np.ndindex(diff.shape):
            causes = tuple(steps[i + 1].name for i, c in enumerate(changes) if c[idx] > tol)
            entries.append(EntryDifference(name, tuple(i + 1 for i in idx), float(diff[idx]),
                                           float(scale[idx]), causes))
    residual = {name: float(np.abs(rungs[-1][k] - ref[k]).max()) for k, name in enumerate(names)}
    if max(residual.values()) > 1e-8:
        # Not an error of the user: an unexplained disagreement is itself a finding.
        entries = [e if e.causes or e.max_abs <= tol else
                   EntryDifference(e.matrix, e.index, e.max_abs, e.pinocchio_max_abs,
                                   ("unexplained",)) for e in entries]
    return Comparison(model, n_samples, entries, steps, residual)
