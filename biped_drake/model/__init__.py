"""The robot model: the kinematic tree read from the model file and everything computed on it.

- `robot`: RobotModel, the model file -> MultibodyPlant -> the tree as arrays, contact points,
  soles, body probes, the paper <-> Drake coordinate conversion (DESIGN "Conventions");
- `dynamics`: the Newton-Euler recursion (Eqs 50-64): kinematics, H, b, point Jacobians;
- `terrain`: the ground (flat, slopes, steps, stairs, holes, tiles) and its specs;
- `legs`: the legs' joint chains, the Newton leg IK and the standing pose.

Imports: numpy, pydrake (parsing, geometry), biped_drake's floors below (rotation, linalg,
gait, _jit).
"""
