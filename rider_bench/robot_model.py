"""The robot model's name, part of every trial's key (`identity.TrialKey.robot_model`).

A trial is only the same trial if the same robot drove it: a change to the simulated base's
dynamics (mass, tyres, motors, track) must set stored trials aside, not mix with new ones. So the
name changes with any change to those parameters; `tests/test_sim.py` checks that the current
parameters' digest is the one registered for `ROBOT_MODEL`, so a parameter change without a new
name fails there (a change to the tyre maths itself, `kernels.tyre_forces`, is not in the
digest: give it a new name by hand). Outside `rider_bench.sim` (which imports pybullet), so the
key can be built without the simulator.
"""

# warthog-1: motors' free speed 3.6 m/s (the robot hardly turned above 2 m/s; until 17 Dec).
# warthog-2: free speed 5.5 m/s, so the robot reaches the paper's 5 m/s and turns while driving.
ROBOT_MODEL = "warthog-2"
# name -> `robot.robot_parameters_digest()` of the parameters it stands for
ROBOT_MODEL_DIGESTS = {"warthog-1": "a6915122a204214f", "warthog-2": "3a00f824efe273b9"}
# Rows stored before schema 6 (the key had no robot model) were driven by this one.
LEGACY_ROBOT_MODEL = "warthog-1"
