"""Foundations for manipulator problems: planning in a robot arm's joint space.

One concept per module: :mod:`.kinematics` (URDF parsing and forward kinematics vectorized over a population),
:mod:`.srdf` (the planning group and the disabled collision pairs), :mod:`.robot` (a robot model: kinematics,
joint limits, collision spheres and meshes), :mod:`.moveit_scene` (MoveIt planning scenes and motion plan
requests), :mod:`.sphere_model` (the vectorized collision model of the search), :mod:`.mesh_verifier` (the
independent fcl verification with the collision meshes), :mod:`.rrt_connect` (a vectorized bidirectional RRT
as a warm start) and :mod:`.drawing` (the arm along a route in its scene: path.png and the ``--animate`` GIF).
Nothing here is registered as a plugin yet; the run path plugs these in.
"""
