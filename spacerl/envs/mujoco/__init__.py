"""The point and ant family on MuJoCo (docs/specification.md §5.2–§5.4).

* :mod:`~spacerl.envs.mujoco.robots`: the robot protocol (:class:`Robots`, a batch of robots);
* :mod:`~spacerl.envs.mujoco.point`: the point robot;
* :mod:`~spacerl.envs.mujoco.ant`: the ant robot, on its model
  (:mod:`~spacerl.envs.mujoco.ant_model`), its subtree-COM kinematics
  (:mod:`~spacerl.envs.mujoco.ant_kinematics`) and batched physics
  (:mod:`~spacerl.envs.mujoco.physics`);
* :mod:`~spacerl.envs.mujoco.task`: a task over a batch of robots, its vectorised environment
  and the Gymnasium environment derived from it (:func:`~spacerl.envs.mujoco.task.single_env`);
* :mod:`~spacerl.envs.mujoco.circle`, :mod:`~spacerl.envs.mujoco.gather`: the two tasks, written
  once against the robot protocol, and their point declarations (the ant's are in ``ant``).

The old module paths (``spacerl.envs.circle`` …) re-export these.
"""
