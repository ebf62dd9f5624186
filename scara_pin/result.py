"""The frozen result of one simulation: time-first arrays and the settings."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .params import ScaraPinError
from .validation import choice


@dataclass(frozen=True)
class SimulationResult:
    """One simulation, time-first arrays at the stored samples.

    t (N,) [s]; q, dq, qd, dqd (N, 4) [rad, m, rad/s, m/s]; u, tau_hat, friction
    (N, 4) [N m, N]; p, p_ref (N, 3) tool-axis position and its reference [m] in the
    URDF frame (``FK(q)`` and ``FK(qd)``); settings: what produced it.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    qd: np.ndarray
    dqd: np.ndarray
    u: np.ndarray
    tau_hat: np.ndarray
    friction: np.ndarray
    p: np.ndarray
    p_ref: np.ndarray
    settings: dict

    ARRAYS = ("t", "q", "dq", "qd", "dqd", "u", "tau_hat", "friction", "p", "p_ref")

    @property
    def e(self) -> np.ndarray:
        """Joint tracking error qd - q (N, 4)."""
        return self.qd - self.q

    def task_positions(self, frame: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(p, p_ref) in ``frame`` ("urdf" | "published"; default: the run's task frame)."""
        from .kinematics import to_published_frame

        frame = frame or self.settings.get("task_frame", "urdf")
        choice(frame, ("urdf", "published"), "task frame")
        if frame == "published":
            return to_published_frame(self.p), to_published_frame(self.p_ref)
        return self.p, self.p_ref

    def save(self, path: str | Path) -> Path:
        """Write the run to ``path`` (.npz); written whole or not at all."""
        path = Path(path)
        if path.suffix != ".npz":
            raise ScaraPinError(f"save path must end in .npz, got {str(path)!r}")
        tmp = path.with_name(path.name + ".part.npz")
        np.savez_compressed(tmp, settings=np.array(json.dumps(self.settings)),
                            **{k: getattr(self, k) for k in self.ARRAYS})
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        path = Path(path)
        if not path.is_file():
            raise ScaraPinError(f"no simulation file {str(path)!r}")
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in cls.ARRAYS}
                settings = json.loads(str(z["settings"]))
        except (KeyError, ValueError, OSError) as exc:
            raise ScaraPinError(f"{str(path)!r} is not a scara-pin simulation file: {exc}") \
                from None
        return cls(**arrays, settings=settings)

    def to_csv(self, path: str | Path) -> Path:
        """Write the time series as CSV, one row per sample (SI units: s, rad or m,
        rad/s or m/s, N m or N); written whole or not at all."""
        path = Path(path)
        header, blocks = ["t_s"], [self.t[:, None]]
        for name in ("q", "qd", "dq", "dqd", "u", "tau_hat", "friction"):
            header += [f"{name}{j + 1}" for j in range(4)]
            blocks.append(getattr(self, name))
        for name in ("p", "p_ref"):
            header += [f"{name}_{a}_m" for a in "xyz"]
            blocks.append(getattr(self, name))
        tmp = path.with_name(path.name + ".part")
        np.savetxt(tmp, np.hstack(blocks), delimiter=",", header=",".join(header), comments="")
        tmp.replace(path)
        return path
