"""``levers``: how fast a point fixed in a serial chain can move, joint by joint.

A lever is a bound, valid in every configuration, of a point's speed per unit of one joint's
motion [m/rad, or m/m for a prismatic joint]. Summed over the joints with weights |dq_i| it
bounds how far the point moves between two configurations, and so how much any distance of it
changes: what the RRT-Connect's certified lines, the dense checks' skipped samples and a free
check's skipped tool placements rest on (:class:`planners.collision.CollisionModel`).

Frames as in :mod:`planners.kernels.chain`: revolute joint i (0-based) turns X_{i+1} ... X_n
about the z axis of X_i, and ``X_{i+1} = X_i Rz(q_i) F_i``. A point fixed in X_f (f > i) moves
on a circle about that axis, at its distance r from it per radian; a point fixed in X_f (f <= i)
does not move. Two rules, each exact where the geometry allows and a bound otherwise:

* :func:`moving`: r of a point joint i moves. Where the joints between do not move the point
  relative to X_{i+1} (it lies on each of their axes), its position there is a constant and r
  is exact; otherwise r <= |xy(t_i)| + sum_{j>i} |t_j| + |p| (triangle inequality: the axis's
  own component of F_i's translation t_i does not count).
* :func:`still`: the speed a point joint i does NOT move would have if it turned about joint i's
  axis: its distance from that axis (exact where constant, else bounded by the chain's reach).
  Turning everything the joint moves by an angle is the same, for a distance between two
  things, as turning everything it does not move back by that angle, so a pair of capsules'
  distance changes at most at the sum of its still points' levers: zero where every point the
  joint does not move lies on its axis (a base column under the first joint), whatever the
  points it moves.
"""

from __future__ import annotations

import numpy as np

# [m] a point this near an axis is taken as on it (its position as constant), and what turning
# it could move it (this x the joint's range) is added to the lever: DH tables' cos(pi/2)
# entries leave ~1e-17 where the geometry has zero.
ON_AXIS = 1e-12


def reach(chain, qlim: np.ndarray) -> np.ndarray:
    """(n,) [m] |t_j|, the translation of each fixed transform F_j, with a prismatic joint's
    largest extension added: what the bounds sum from a joint's axis out to a point."""
    t = np.linalg.norm(chain.fixed[:, :3, 3], axis=1)
    return t + np.where(chain.prismatic, np.abs(qlim).max(axis=1) + np.abs(chain.offset), 0.0)


def _span(qlim: np.ndarray) -> np.ndarray:
    """(n,) [rad] the largest turn of each joint (its range, at most a whole turn's worth)."""
    return np.minimum(qlim[:, 1] - qlim[:, 0], 4.0 * np.pi)


def _down(chain, qlim, frame: int, p: np.ndarray, k: int):
    """The point p (3,) fixed in X_frame in X_k's coordinates (k <= frame) and the slop [m] of
    that (ON_AXIS x the spans of the joints it was taken as on the axes of), or None where a
    joint k ... frame - 1 moves it relative to X_k."""
    x, slop = np.asarray(p, dtype=float), 0.0
    for j in range(frame - 1, k - 1, -1):
        F = chain.fixed[j]
        y = F[:3, :3] @ x + F[:3, 3]
        off = float(np.hypot(y[0], y[1]))
        if chain.prismatic[j] or off > ON_AXIS:
            return None
        x, slop = y, slop + off * _span(qlim)[j]
    return x, slop


def _up(chain, qlim, frame: int, p: np.ndarray, k: int):
    """The point p (3,) fixed in X_frame in X_k's coordinates (k >= frame), with its slop as in
    :func:`_down`, or None where a joint frame ... k - 1 moves X_k relative to it."""
    x, slop = np.asarray(p, dtype=float), 0.0
    for j in range(frame, k):
        off = float(np.hypot(x[0], x[1]))
        if chain.prismatic[j] or off > ON_AXIS:
            return None
        F = chain.fixed[j]
        x, slop = F[:3, :3].T @ (x - F[:3, 3]), slop + off * _span(qlim)[j]
    return x, slop


def moving(chain, qlim: np.ndarray, frame: int, p: np.ndarray) -> np.ndarray:
    """(n,) per joint i, a bound of the speed of the point p (3,) fixed in X_frame per unit of
    joint i's motion: 0 for i >= frame (it does not move it), 1 for a prismatic joint, else its
    distance from joint i's axis (module docstring)."""
    n = len(chain.prismatic)
    out = np.zeros(n)
    t = reach(chain, qlim)
    for i in range(min(frame, n)):
        if chain.prismatic[i]:
            out[i] = 1.0
            continue
        F = chain.fixed[i]
        known = _down(chain, qlim, frame, p, i + 1)
        if known is not None:
            x, slop = known
            y = F[:3, :3] @ x + F[:3, 3]
            out[i] = float(np.hypot(y[0], y[1])) + slop
        else:
            w = t[i + 1 : frame].sum() + float(np.linalg.norm(p))
            out[i] = float(np.hypot(F[0, 3], F[1, 3])) + w
    return out


def still(chain, qlim: np.ndarray, frame: int, p: np.ndarray) -> np.ndarray:
    """(n,) per joint i, the lever of the point p (3,) fixed in X_frame under the reverse turn
    about joint i's axis, for the joints that do not move it (i >= frame): its distance from that
    axis (1 for a prismatic joint); 0 for the joints that move it (module docstring)."""
    n = len(chain.prismatic)
    out = np.zeros(n)
    t = reach(chain, qlim)
    for i in range(frame, n):
        if chain.prismatic[i]:
            out[i] = 1.0
            continue
        known = _up(chain, qlim, frame, p, i)
        if known is not None:
            x, slop = known
            out[i] = float(np.hypot(x[0], x[1])) + slop
        else:
            out[i] = t[frame:i].sum() + float(np.linalg.norm(p))
    return out


_CACHE: dict[bytes, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def chain_levers(chain, qlim: np.ndarray, cap_frame: np.ndarray, cap_point: np.ndarray):
    """Per capsule (C, 2 endpoints fixed in the frames ``cap_frame`` at ``cap_point`` (C, 2,
    3)), the larger of its endpoints' :func:`moving` and :func:`still` levers, each (C, n), and
    the tool origin's :func:`moving` (n,): copies of values cached by the arm's geometry and
    range (a plan builds several worlds of one arm, the dense and the coarse query and again for
    every scenario: 1.4-2.5 ms each to compute)."""
    parts = (chain.fixed, chain.offset, chain.prismatic, chain.tool, qlim, cap_frame, cap_point)
    key = b"".join(np.ascontiguousarray(a).tobytes() + str(np.shape(a)).encode() for a in parts)
    if key not in _CACHE:
        C, n = len(cap_frame), len(chain.prismatic)
        go, stay = np.zeros((C, n)), np.zeros((C, n))
        for c in range(C):
            for f, p in zip(cap_frame[c], cap_point[c], strict=True):
                go[c] = np.maximum(go[c], moving(chain, qlim, int(f), p))
                stay[c] = np.maximum(stay[c], still(chain, qlim, int(f), p))
        tool = moving(chain, qlim, n, np.asarray(chain.tool)[:3, 3])
        if len(_CACHE) > 256:  # arms come and go in a long sweep: keep the cache small
            _CACHE.clear()
        _CACHE[key] = (go, stay, tool)
    return tuple(a.copy() for a in _CACHE[key])
