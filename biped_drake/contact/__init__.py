"""The impulse problem of contact (paper Eqs 65-84) and its solvers.

Imports: numpy, pydrake.solvers (Clarabel through MathematicalProgram), biped_drake.linalg,
biped_drake._jit.
"""

from biped_drake.contact.solver import (
    ImpulseResult,
    ImpulseSolver,
    contact_frames,
    contact_geometry,
    kkt_residuals,
    normal_target,
    penetration_bias,
    point_twist_rows,
    solve_impulse,
)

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
