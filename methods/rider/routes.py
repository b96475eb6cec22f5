"""RIDER's collection routes: a fresh random route across the whole train section per episode.

The sampler lives in :mod:`rider_bench.privileged_routes` (shared, draw for draw the same, with
the Gym env's ``route_sampling="map"``, so sb3-ppo trains on the same coverage).
"""

from rider_bench.privileged_routes import START_CLEARANCE, WAYPOINT_SPACING, RouteSampler

__all__ = ["START_CLEARANCE", "WAYPOINT_SPACING", "RouteSampler"]
