"""The frozen result of one simulation: time-first arrays and the settings."""

from __future__ import annotations

import json
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np

from .io import write_file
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

    def npz_writer(self) -> Callable[[BinaryIO], None]:
        """A writer of this run as .npz, for :func:`scara_pin.io.write_files`."""
        def write(fh: BinaryIO) -> None:
            np.savez_compressed(fh, settings=np.array(json.dumps(self.settings)),
                                **{k: getattr(self, k) for k in self.ARRAYS})
        return write

    def save(self, path: str | Path, *, overwrite: bool = False) -> Path:
        """Write the run to ``path`` (.npz), whole or not at all; an existing file is
        replaced only with ``overwrite``."""
        path = Path(path)
        if path.suffix != ".npz":
            raise ScaraPinError(f"save path must end in .npz, got {str(path)!r}")
        return write_file(path, self.npz_writer(), overwrite=overwrite,
                          option="overwrite=True (CLI: --force)")

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        path = Path(path)
        if not path.is_file():
            raise ScaraPinError(f"no simulation file {str(path)!r}")
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in cls.ARRAYS}
                settings = json.loads(str(z["settings"]))
        except (KeyError, ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
            raise ScaraPinError(f"{str(path)!r} is not a scara-pin simulation file "
                                f"(damaged or of another kind: {exc})") from None
        problem = cls._check_loaded(arrays, settings)
        if problem:
            raise ScaraPinError(f"{str(path)!r} is not a valid scara-pin simulation file: "
                                f"{problem}")
        return cls(**arrays, settings=settings)

    @classmethod
    def _check_loaded(cls, arrays: dict, settings) -> str | None:
        """What is wrong with arrays and settings read from a file, or None."""
        if not isinstance(settings, dict):
            return "its settings are not a JSON object"
        t = arrays["t"]
        if t.ndim != 1 or t.size < 1 or t.dtype.kind != "f":
            return f"t must be a 1-D float array, got shape {t.shape} of {t.dtype}"
        n = arrays["q"].shape[1] if arrays["q"].ndim == 2 else -1
        for k in cls.ARRAYS[1:]:
            a = arrays[k]
            width = 3 if k in ("p", "p_ref") else n
            if a.dtype.kind != "f" or a.shape != (t.size, width):
                return f"{k} has shape {a.shape} of {a.dtype}, expected ({t.size}, {width}) float"
        for k in cls.ARRAYS:
            if not np.isfinite(arrays[k]).all():
                return f"{k} holds NaN or infinite values"
        return None

    def csv_writer(self) -> Callable[[BinaryIO], None]:
        """A writer of the time series as CSV, for :func:`scara_pin.io.write_files`."""
        header, blocks = ["t_s"], [self.t[:, None]]
        for name in ("q", "qd", "dq", "dqd", "u", "tau_hat", "friction"):
            header += [f"{name}{j + 1}" for j in range(self.q.shape[1])]
            blocks.append(getattr(self, name))
        for name in ("p", "p_ref"):
            header += [f"{name}_{a}_m" for a in "xyz"]
            blocks.append(getattr(self, name))

        def write(fh: BinaryIO) -> None:
            np.savetxt(fh, np.hstack(blocks), delimiter=",", header=",".join(header),
                       comments="")
        return write

    def to_csv(self, path: str | Path, *, overwrite: bool = False) -> Path:
        """Write the time series as CSV, one row per sample (SI units: s, rad or m,
        rad/s or m/s, N m or N), whole or not at all."""
        return write_file(path, self.csv_writer(), overwrite=overwrite,
                          option="overwrite=True (CLI: --force)")
