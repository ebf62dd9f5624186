"""Scans over the joint space and the workspace: the conditioning of the task Jacobian J
and of the mass matrix M (the variant-versus-standard comparison of Ch. 3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.kinematics import (
    elbow_config,
    ik,
    jacobian_condition,
    jacobian_det,
    manipulability,
    singular_elbow_angles,
)
from ..model.robot import Robot
from .terms import mass_matrix


@dataclass(frozen=True)
class JointScan:
    """Conditioning over a (theta1, theta_elbow) grid; arrays of shape (n1, ne)."""

    theta1: np.ndarray
    theta_elbow: np.ndarray
    det: np.ndarray
    manipulability: np.ndarray
    condition: np.ndarray
    singular_elbow_angles: np.ndarray  #: roots of det along theta_elbow in [-pi, pi] [rad]


@dataclass(frozen=True)
class WorkspaceScan:
    """Conditioning over an (x, y) grid at height z; arrays of shape (ny, nx).

    ``reachable`` marks the grid points inside the annulus; the maps hold NaN elsewhere.
    """

    x: np.ndarray
    y: np.ndarray
    z: float
    elbow: int
    reachable: np.ndarray
    det: np.ndarray
    manipulability: np.ndarray
    condition: np.ndarray
    mass_eigenvalues: np.ndarray  #: (ny, nx, n) eigenvalues of M, ascending
    mass_condition: np.ndarray



def joint_space_scan(robot: Robot, *, n_theta1: int = 37, n_elbow: int = 73) -> JointScan:
    """det, manipulability and condition of J over theta1 x theta_elbow in [-pi, pi]^2."""
    t1 = np.linspace(-np.pi, np.pi, n_theta1)
    te = np.linspace(-np.pi, np.pi, n_elbow)
    T1, TE = np.meshgrid(t1, te, indexing="ij")
    q = elbow_config(robot, T1, TE)
    shape = T1.shape
    return JointScan(
        theta1=t1,
        theta_elbow=te,
        det=jacobian_det(robot, q).reshape(shape),
        manipulability=manipulability(robot, q).reshape(shape),
        condition=jacobian_condition(robot, q).reshape(shape),
        singular_elbow_angles=singular_elbow_angles(robot),
    )


def workspace_scan(robot: Robot, *, n: int = 61, z: float | None = None,
                   elbow: int = +1) -> WorkspaceScan:
    """J and M conditioning over a square (x, y) grid covering the reach L1 + L3."""
    par = robot.params
    reach = par.L1 + par.L3
    z = par.d0 if z is None else float(z)
    xs = np.linspace(-reach, reach, n)
    X, Y = np.meshgrid(xs, xs)
    r = np.hypot(X, Y)
    reachable = (r <= reach) & (r >= abs(par.L1 - par.L3)) & (r > 1e-9)
    pts = np.column_stack([X[reachable], Y[reachable], np.full(reachable.sum(), z)])
    q = ik(robot, pts, elbow=elbow)
    nan = np.full(X.shape, np.nan)

    def field(values):
        out = nan.copy()
        out[reachable] = values
        return out

    eig = np.linalg.eigvalsh(mass_matrix(robot, q))
    eig_map = np.full((*X.shape, robot.nv), np.nan)
    eig_map[reachable] = eig
    return WorkspaceScan(
        x=xs, y=xs, z=z, elbow=elbow, reachable=reachable,
        det=field(jacobian_det(robot, q)),
        manipulability=field(manipulability(robot, q)),
        condition=field(jacobian_condition(robot, q)),
        mass_eigenvalues=eig_map,
        mass_condition=field(eig[:, -1] / eig[:, 0]),
    )
