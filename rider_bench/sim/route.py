"""Where the robot is along its route: arc-length projection and the next waypoint."""

from __future__ import annotations

import math

import numpy as np


class RouteTracker:
    """Projects the robot onto the waypoint polyline; progress never jumps ahead by more
    than a few segments, so a route that doubles back is followed in order."""

    LOOKAHEAD_SEGMENTS = 3
    REACHED = 0.5  # metres of arc length past which a waypoint counts as passed

    def __init__(self, waypoints: np.ndarray) -> None:
        self.points = np.asarray(waypoints, dtype=np.float64)
        self.seg = np.diff(self.points, axis=0)
        self.seg_len = np.maximum(np.linalg.norm(self.seg, axis=1), 1e-9)
        self.cum = np.concatenate([[0.0], np.cumsum(self.seg_len)])
        self.total = float(self.cum[-1])
        self.segment = 0
        self.progress = 0.0

    def update(self, x: float, y: float) -> float:
        """Advance the projection to (x, y); returns metres left along the route."""
        if len(self.seg) == 0:
            return 0.0
        lo = max(self.segment - 1, 0)
        hi = min(self.segment + self.LOOKAHEAD_SEGMENTS, len(self.seg))
        rel = np.array([x, y]) - self.points[lo:hi]
        t = np.clip(np.sum(rel * self.seg[lo:hi], axis=1) / self.seg_len[lo:hi] ** 2, 0.0, 1.0)
        off = rel - t[:, None] * self.seg[lo:hi]
        k = int(np.argmin(np.sum(off * off, axis=1)))
        self.segment = lo + k
        self.progress = float(self.cum[self.segment] + t[k] * self.seg_len[self.segment])
        return self.remaining

    @property
    def remaining(self) -> float:
        return max(self.total - self.progress, 0.0)

    @property
    def waypoint_index(self) -> int:
        """Index of the next waypoint not yet passed (the goal once all others are)."""
        idx = int(np.searchsorted(self.cum, self.progress + self.REACHED, side="right"))
        return min(max(idx, 1), len(self.points) - 1)

    def heading_error(self, x: float, y: float, yaw: float) -> float:
        wx, wy = self.points[self.waypoint_index]
        err = math.atan2(wy - y, wx - x) - yaw
        return (err + math.pi) % (2 * math.pi) - math.pi
