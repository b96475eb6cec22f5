"""Random routes across a whole world section for the learners' demonstrations and ECGM's rollouts,
so they cover the map (its streets, corners and obstacle kinds), not only the one route it was
generated with.

The sampler lives in :mod:`rider_bench.privileged_routes` (ground truth, training data only), beside
RIDER's and the Gym env's; these names stay importable from here.
"""

from rider_bench.privileged_routes import MAX_DETOUR, START_CLEARANCE, WAYPOINT_SPACING, random_routes

__all__ = ["MAX_DETOUR", "START_CLEARANCE", "WAYPOINT_SPACING", "random_routes"]
