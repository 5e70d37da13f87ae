"""The impulse problem of contact (paper Eqs 65-84) and its solvers, one module per concept.

`problem` (the problem of Eqs 66-71: geometry, normal target, compiled assembly, KKT
residuals), `certify` (the acceptance tests of Eqs 79-84), `active_set` (the exact
shortcuts), `interior_point` (the compiled interior point) and `solver` (`ImpulseSolver`,
the front end, with Clarabel through Drake's MathematicalProgram). Imports: numpy,
pydrake.solvers, biped_drake.linalg, biped_drake._jit.
"""

from biped_drake.contact.problem import (
    ImpulseResult,
    contact_frames,
    contact_geometry,
    kkt_residuals,
    normal_target,
    penetration_bias,
    point_twist_rows,
)
from biped_drake.contact.solver import ImpulseSolver, solve_impulse

__all__ = [
    "ImpulseResult",
    "ImpulseSolver",
    "contact_frames",
    "contact_geometry",
    "kkt_residuals",
    "normal_target",
    "penetration_bias",
    "point_twist_rows",
    "solve_impulse",
]
