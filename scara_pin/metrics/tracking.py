"""Tracking metrics, pure functions of a :class:`~scara_pin.sim.result.SimulationResult`.

As the thesis reports them (its tables of Ch. 5), over the stored samples:

- per joint: mean and SD of e = q_ref - q (SD with N - 1, as MATLAB's ``std``);
- per task axis: mean and SD of FK(q_ref) - FK(q), in the run's task frame;
- maximum input torque: the signed max of u over time (u(0) = 0, so a joint
  whose u stays negative reports 0, as published), beside peak |u|;

and beyond: average |u|, RMS errors, contour error (distance of the tool to the
reference path), and chattering as the total variation per second of u averaged over
5 ms bins (per joint, in the joint's units).
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np

from ..core.error_stats import distance_rms, error_stats
from ..model.actuators import joint_keys
from ..sim.result import SimulationResult


def joint_error(result: SimulationResult) -> dict[str, np.ndarray]:
    """mean, sd, rms, max_abs of e = q_ref - q per joint (n,) [rad or m].

    result : a SimulationResult
    """
    return error_stats(result.q_ref - result.q)


def task_error(result: SimulationResult, frame: str | None = None) -> dict[str, np.ndarray]:
    """mean, sd, rms, max_abs of FK(q_ref) - FK(q) per axis x, y, z (3,) [m].

    result : a SimulationResult; frame : "urdf" or "published" (default the run's)
    """
    p, p_ref = result.task_positions(frame)
    return error_stats(p_ref - p)


def yaw_error(result: SimulationResult) -> dict[str, float]:
    """mean, sd, rms, max_abs of the tool's yaw error yaw_ref - yaw [rad] (unwrapped:
    turns count). The pose error is this and :func:`task_error`, never summed.

    result : a SimulationResult
    """
    return {k: float(v[0]) for k, v in error_stats((result.yaw_ref - result.yaw)[:, None]).items()}


#: A joint misses its reference when ``max |q_ref - q|`` exceeds this, by its unit.
MISS_TOLERANCE = {"rad": 0.1, "m": 0.01}


def missed_joints(result: SimulationResult) -> list[int]:
    """The joints (1-based) whose ``max |q_ref - q|`` exceeds :data:`MISS_TOLERANCE` of
    their unit: the run does not follow its reference there.

    result : a SimulationResult
    """
    worst = np.abs(result.q_ref - result.q).max(axis=0)
    return [j + 1 for j, (w, u) in enumerate(zip(worst, result.info.joint_units, strict=True))
            if w > MISS_TOLERANCE[u]]


def missed_words(result: SimulationResult) -> str:
    """:func:`missed_joints` as a table writes it: "2, 4", or "-" for none."""
    return ", ".join(map(str, missed_joints(result))) or "-"


def torque(result: SimulationResult) -> dict[str, np.ndarray]:
    """max (signed, as published), min, peak_abs, mean_abs, rms of u per joint [N m, N]."""
    u = result.u
    return {
        "max": u.max(axis=0),
        "min": u.min(axis=0),
        "peak_abs": np.abs(u).max(axis=0),
        "mean_abs": np.abs(u).mean(axis=0),
        "rms": np.sqrt((u**2).mean(axis=0)),
    }


def saturation(result: SimulationResult) -> dict[str, list]:
    """Where a run met its limits, per joint: ``torque_fraction`` of the samples with
    ``|u|`` at the torque limit, ``torque_first_s`` the first such time [s] (None if never);
    ``speed_ratio`` max ``|dq|`` over the speed limit and ``speed_first_s`` the first time
    it exceeds it (None if never, or without actuators)."""
    n = result.n_joints
    out = {"torque_fraction": [0.0] * n, "torque_first_s": [None] * n,
           "speed_ratio": [None] * n, "speed_first_s": [None] * n}
    lim = result.info.torque_limit
    if lim is not None:
        at = np.abs(result.u) >= np.asarray(lim) * (1 - 1e-9)
        out["torque_fraction"] = at.mean(axis=0).tolist()
        out["torque_first_s"] = [float(result.t[np.argmax(at[:, j])]) if at[:, j].any()
                                 else None for j in range(n)]
    v = result.info.speed_limit
    if v is not None:
        ratio = np.abs(result.dq) / np.asarray(v)
        out["speed_ratio"] = ratio.max(axis=0).tolist()
        out["speed_first_s"] = [float(result.t[np.argmax(ratio[:, j] > 1)])
                                if (ratio[:, j] > 1).any() else None for j in range(n)]
    return out


#: The rate [Hz] of the bins over which chattering averages u (so that it converges).
CHATTERING_RATE_HZ = 200.0


def chattering(result: SimulationResult, *, rate_hz: float = CHATTERING_RATE_HZ) -> np.ndarray:
    """Chattering per joint: the total variation per second of u averaged over bins of
    1/``rate_hz`` seconds, sum |ubar_k+1 - ubar_k| / T [N m/s, or N/s for a prismatic
    joint].

    The bin means filter out what happens within a bin (5 ms), so the figure converges
    as the step shrinks (the total variation of the raw samples grows with their
    number); where the samples are sparser than the bins, u is interpolated on the bin
    centres. It is per joint, never summed over joints of different units.
    """
    t, u = result.t, result.u
    T = t[-1] - t[0]
    if T <= 0:
        return np.zeros(u.shape[1])
    ubar, counts, edges = bin_means(t, u, rate_hz)
    if np.any(counts == 0):  # sparser samples than bins: interpolate on the bin centres
        centres = np.minimum(edges + 0.5 / rate_hz, t[-1])
        ubar = np.column_stack([np.interp(centres, t, u[:, j]) for j in range(u.shape[1])])
    return np.abs(np.diff(ubar, axis=0)).sum(axis=0) / T


def bin_means(t: np.ndarray, u: np.ndarray, rate_hz: float):
    """Means of u (N, n) over bins of 1/rate_hz seconds from t[0]: (means (B, n), samples
    per bin (B,), bin starts (B,)); an empty bin's mean is NaN."""
    edges = t[0] + np.arange(int(np.floor((t[-1] - t[0]) * rate_hz)) + 1) / rate_hz
    idx = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(edges) - 1)
    counts = np.bincount(idx, minlength=len(edges))
    sums = np.column_stack([np.bincount(idx, weights=u[:, j], minlength=len(edges))
                            for j in range(u.shape[1])])
    with np.errstate(invalid="ignore", divide="ignore"):
        return sums / counts[:, None], counts, edges


def task_rms(result: SimulationResult) -> float:
    """RMS task-space position error sqrt(mean ||FK(q_ref) - FK(q)||^2) [m], one number
    for all axes (the same in either task frame).

    result : a SimulationResult
    """
    p, p_ref = result.task_positions("urdf")
    return distance_rms(p_ref - p)


def point_to_polyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance of each point (N, 3) to a polyline (M, 3) [m]: the least distance to any
    of its segments, exactly.

    The segments sit in a tree of axis-aligned boxes (8 consecutive segments a leaf,
    8 boxes a node: a path sampled in time is spatially coherent). Each point starts from
    the segments near the previous point's nearest one (and near its own time's), and
    descends only into boxes closer than the best distance found so far.
    """
    polyline = np.ascontiguousarray(polyline, dtype=float)
    points = np.ascontiguousarray(points, dtype=float)
    if len(polyline) == 1:
        return np.linalg.norm(points - polyline[0], axis=1)
    lo, hi, first, count = _segment_boxes(polyline)
    return _polyline_distances(points, polyline, lo, hi, first, count)


_LEAF = 8  # segments in a leaf box; boxes in a node


@numba.njit(cache=True)
def _segment_boxes(V):
    """The tree of boxes over the segments of V: lo, hi (nodes, 3) for every level from
    the leaves up (level l's nodes start at first[l], count[l] of them)."""
    m = V.shape[0] - 1
    counts = [-(-m // _LEAF)]
    while counts[-1] > 1:
        counts.append(-(-counts[-1] // _LEAF))
    levels = len(counts)
    first = np.zeros(levels, dtype=np.int64)
    count = np.zeros(levels, dtype=np.int64)
    total = 0
    for lev in range(levels):
        first[lev] = total
        count[lev] = counts[lev]
        total += counts[lev]
    lo = np.empty((total, 3))
    hi = np.empty((total, 3))
    for b in range(count[0]):
        for x in range(3):
            lo[b, x] = np.inf
            hi[b, x] = -np.inf
        for s in range(b * _LEAF, min((b + 1) * _LEAF, m)):
            for x in range(3):
                lo[b, x] = min(lo[b, x], V[s, x], V[s + 1, x])
                hi[b, x] = max(hi[b, x], V[s, x], V[s + 1, x])
    for lev in range(1, levels):
        below = first[lev - 1]
        for b in range(count[lev]):
            node = first[lev] + b
            for x in range(3):
                lo[node, x] = np.inf
                hi[node, x] = -np.inf
            for c in range(b * _LEAF, min((b + 1) * _LEAF, count[lev - 1])):
                for x in range(3):
                    lo[node, x] = min(lo[node, x], lo[below + c, x])
                    hi[node, x] = max(hi[node, x], hi[below + c, x])
    return lo, hi, first, count


@numba.njit(cache=True)
def _segment_d2(p, V, a):
    """Squared distance of point p to segment a of V (the clamped projection)."""
    ab2 = 0.0
    dot = 0.0
    for x in range(3):
        ab = V[a + 1, x] - V[a, x]
        ab2 += ab * ab
        dot += (p[x] - V[a, x]) * ab
    w = min(max(dot / max(ab2, 1e-300), 0.0), 1.0)
    d2 = 0.0
    for x in range(3):
        diff = V[a, x] + w * (V[a + 1, x] - V[a, x]) - p[x]
        d2 += diff * diff
    return d2


@numba.njit(cache=True)
def _polyline_distances(points, V, lo, hi, first, count):
    n = points.shape[0]
    m = V.shape[0] - 1
    levels = first.shape[0]
    out = np.empty(n)
    stack = np.empty((_LEAF * levels + 1, 2), dtype=np.int64)  # (level, index)
    best_seg = 0
    for i in range(n):
        p = points[i]
        best = np.inf
        guess = min(m - 1, i * m // max(n - 1, 1))  # the segment of this point's time
        for centre in (best_seg, guess):
            for a in range(max(centre - 2, 0), min(centre + 3, m)):
                d2 = _segment_d2(p, V, a)
                if d2 < best:
                    best, best_seg = d2, a
        top = 0
        stack[0, 0], stack[0, 1] = levels - 1, 0
        while top >= 0:
            lev, b = stack[top, 0], stack[top, 1]
            top -= 1
            node = first[lev] + b
            d2 = 0.0
            for x in range(3):
                g = max(lo[node, x] - p[x], 0.0, p[x] - hi[node, x])
                d2 += g * g
            if d2 >= best:
                continue
            if lev == 0:
                for a in range(b * _LEAF, min((b + 1) * _LEAF, m)):
                    d2 = _segment_d2(p, V, a)
                    if d2 < best:
                        best, best_seg = d2, a
            else:
                for c in range(b * _LEAF, min((b + 1) * _LEAF, count[lev - 1])):
                    top += 1
                    stack[top, 0], stack[top, 1] = lev - 1, c
        out[i] = np.sqrt(best)
    return out


def contour_error(result: SimulationResult) -> dict[str, float]:
    """Distance of the tool from the reference *path* (not the moving target) [m].

    The path is the reference tool trajectory FK(q_ref) over the run, taken as a
    polyline. Returns mean, rms and max over the samples.
    """
    d = point_to_polyline(result.p, result.p_ref)
    return {"mean": float(d.mean()), "rms": float(np.sqrt((d**2).mean())),
            "max": float(d.max())}


def flat_metric_names(joints: Sequence[str]) -> list[str]:
    """The names of :func:`flat_metrics` for the joints named ``joints`` (their
    :func:`~scara_pin.model.actuators.joint_keys`: the SCARA's roles base, elbow, lift,
    tool, else joint1..), in their order: e_{joint}_{mean,sd,rms},
    task_{x,y,z}_{mean,sd}, u_{joint}_{max,peak}, contour_mean, contour_max,
    u_{joint}_chattering, yaw_{mean,rms,max} (the tool's yaw error, rad) and missed_joints
    (how many joints miss their reference, :func:`missed_joints`). Named by role, a
    column holds one unit on both SCARAs (the lift is joint 2 of rprr and joint 3 of
    rrpr)."""
    return ([f"e_{j}_{s}" for s in ("mean", "sd", "rms") for j in joints]
            + [f"task_{a}_{s}" for s in ("mean", "sd") for a in "xyz"]
            + [f"u_{j}_max" for j in joints] + [f"u_{j}_peak" for j in joints]
            + ["contour_mean", "contour_max"] + [f"u_{j}_chattering" for j in joints]
            + [f"yaw_{s}" for s in ("mean", "rms", "max")] + ["missed_joints"])


def flat_metrics(result: SimulationResult) -> tuple[dict[str, float], dict[str, str]]:
    """The metrics of one run as flat name -> value and name -> unit (a sweep's row),
    named as :func:`flat_metric_names`.

    Joint metrics are per joint, each in that joint's unit (rad or m; N m or N), and
    never summed over joints.
    """
    je, te, tq = joint_error(result), task_error(result), torque(result)
    c = contour_error(result)
    chat = chattering(result)
    values: dict[str, float] = {}
    units: dict[str, str] = {}
    keys = joint_keys(result.info.robot, result.n_joints)
    for j, (key, u, force) in enumerate(zip(keys, result.info.joint_units,
                                            result.info.torque_units, strict=True)):
        for s in ("mean", "sd", "rms"):
            values[f"e_{key}_{s}"], units[f"e_{key}_{s}"] = float(je[s][j]), u
        values[f"u_{key}_max"], units[f"u_{key}_max"] = float(tq["max"][j]), force
        values[f"u_{key}_peak"], units[f"u_{key}_peak"] = float(tq["peak_abs"][j]), force
        values[f"u_{key}_chattering"], units[f"u_{key}_chattering"] = (float(chat[j]),
                                                                     f"{force}/s")
    for k, a in enumerate("xyz"):
        for s in ("mean", "sd"):
            values[f"task_{a}_{s}"], units[f"task_{a}_{s}"] = float(te[s][k]), "m"
    for s in ("mean", "max"):
        values[f"contour_{s}"], units[f"contour_{s}"] = c[s], "m"
    ye = yaw_error(result)
    for s, key in (("mean", "mean"), ("rms", "rms"), ("max", "max_abs")):
        values[f"yaw_{s}"], units[f"yaw_{s}"] = ye[key], "rad"
    values["missed_joints"], units["missed_joints"] = float(len(missed_joints(result))), "1"
    order = flat_metric_names(keys)
    return {k: values[k] for k in order}, {k: units[k] for k in order}


def summary(result: SimulationResult) -> dict:
    """All metrics of one run as plain lists and floats (JSON-ready, SI units)."""
    je, te, tq = joint_error(result), task_error(result), torque(result)
    info = result.info
    return {
        "robot": info.robot,
        "trajectory": info.trajectory,
        "controller": info.controller,
        "conventions": info.conventions,
        "task_frame": info.task_frame,
        "joint_units": list(info.joint_units),
        "joint_error": {k: v.tolist() for k, v in je.items()},
        "task_error": {k: v.tolist() for k, v in te.items()},
        "yaw_error": yaw_error(result),
        "missed_joints": missed_joints(result),
        "max_torque": tq["max"].tolist(),
        "peak_abs_torque": tq["peak_abs"].tolist(),
        "mean_abs_torque": tq["mean_abs"].tolist(),
        "rms_torque": tq["rms"].tolist(),
        "contour_error": contour_error(result),
        "chattering": chattering(result).tolist(),
        "integrator": info.integrator,
        "dt": info.dt,
        "steps": info.steps,
        "wall_time_s": info.wall_time_s,
        "friction": info.friction,
        "reference": info.reference,
        "actuators": info.actuators,
        "torque_limit": info.torque_limit,
        "speed_limit": info.speed_limit,
        "saturation": saturation(result),
        "units": {"joint_error": "per joint: joint_units", "task_error": "m",
                  "torque_limit": "as max_torque", "speed_limit": "rad/s or m/s",
                  "saturation": "fractions of the samples; times in s",
                  "yaw_error": "rad", "missed_joints": "1-based joint numbers",
                  "max_torque": "per joint: N m (revolute) or N (prismatic)",
                  "peak_abs_torque": "as max_torque", "mean_abs_torque": "as max_torque",
                  "rms_torque": "as max_torque", "contour_error": "m",
                  "chattering": "per joint: N m/s or N/s", "dt": "s", "wall_time_s": "s"},
    }
