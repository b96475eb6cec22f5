"""Every obstacle of a world must exist as a collision shape.

PyBullet keeps only the first 16 children of a compound collision shape and drops the rest
silently; before the scene split its compounds, most obstacles of the benchmark worlds had no
collision shape at all and a robot drove through parked cars without a collision.
"""

import pybullet as p

from rider_bench.planner import Action
from rider_bench.sim.episode import Episode
from rider_bench.trial import EpisodeConfig
from rider_bench.worlds.testing import flat_world
from rider_bench.worlds.world import Obstacle


def _posts(n: int) -> tuple[Obstacle, ...]:
    # A row of posts beside the route, 3 m apart: far more than one compound holds.
    return tuple(Obstacle(kind="lamp", shape="cylinder", x=3.0 * i, y=6.0, yaw=0.0, size=(0.15, 0.15, 3.0),
                          color=(0.2, 0.2, 0.2)) for i in range(n))


def test_every_obstacle_has_a_collision_shape():
    world = flat_world(route_length=130.0, obstacles=_posts(40), width=20.0)
    with Episode(world, EpisodeConfig(), seed=0) as ep:
        ep.reset()
        missing = []
        for i, o in enumerate(world.obstacles):
            p.resetBasePositionAndOrientation(ep.robot.body, [o.x, o.y, 0.5], [0, 0, 0, 1],
                                              physicsClientId=ep.client)
            p.performCollisionDetection(physicsClientId=ep.client)
            contacts = p.getContactPoints(bodyA=ep.robot.body, physicsClientId=ep.client)
            if not any(c[2] in ep.scene.obstacle_bodies for c in contacts):
                missing.append(i)
    assert missing == []


def test_driving_into_the_last_of_many_obstacles_is_a_collision():
    posts = _posts(39) + (Obstacle(kind="lamp", shape="cylinder", x=8.0, y=0.0, yaw=0.0,
                                   size=(0.15, 0.15, 3.0), color=(0.2, 0.2, 0.2)),)
    world = flat_world(route_length=20.0, obstacles=posts, width=20.0)
    with Episode(world, EpisodeConfig(), seed=0) as ep:
        ep.reset()
        reason = None
        for _ in range(15 * 10):
            out = ep.step(Action(2.0, 0.0))
            if out.done:
                reason = out.reason
                break
    assert reason == "collision"
