"""The paper's controller, as plain math (no Drake systems; the walking package wraps them).

- `dipm`: the discrete inverted-pendulum foot placement (Eqs 37-42), the commanded gaits;
- `swing`: the swing-foot trajectory (Eqs 43-44);
- `posture`: the COM/attitude feedback (Eq 16) and the foot-wrench QP (Eqs 17-36);
- `whole_body`: hybrid position/force control of the legs as computed torque;
- `reference`: the COM command and the posture target; `plan`: the footstep plan layout.

Imports: numpy, pydrake.solvers (the QP), biped_drake (model, linalg, rotation, gait).
"""
