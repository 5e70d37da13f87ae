"""biped_drake: Fujimoto & Kawamura (1998) force-interaction biped as a Drake diagram.

The public API (DESIGN "Public API"), importable from the top level::

    from biped_drake import (RobotModel, ImpulsePlant, DrakePlant, WalkConfig,
                             build_walking_diagram, run_walk, Flat, Slope, Steps)

These names are loaded on first use (PEP 562), so ``import biped_drake`` itself stays
cheap (no pydrake, numba or matplotlib import until a name is needed). The package's floors,
each importing only from those below it (DESIGN "Layout"):

  _jit, gait                 the numba decorator; support codes and the gait schedule
  linalg, rotation, config   small dense kernels; rotations; the typed run configuration
  model/                     robot, dynamics, terrain, legs
  contact/                   the impulse problem (Eqs 65-84) and its solvers
  control/                   DIPM, swing, posture feedback and the foot-wrench QP, whole body
  sim/                       ImpulsePlant, DrakePlant, the verifier, divergence checks
  report/                    metrics, results folder, figures
  viz/                       Meshcat and the offline replay
  walking/                   the controller LeafSystems, setup, diagram, run, fall monitor
  sweep/, cli, precompile    grids of runs on Dask; the command line; the numba cache
"""

from __future__ import annotations

import importlib
from pathlib import Path

__all__ = [
    "DrakePlant",
    "Flat",
    "ImpulsePlant",
    "RobotModel",
    "Slope",
    "Steps",
    "WalkConfig",
    "build_walking_diagram",
    "model_path",
    "models_dir",
    "run_walk",
    "terrain_from_spec",
]

_LAZY = {  # public name: the module that defines it
    "DrakePlant": "biped_drake.sim.drake_plant",
    "Flat": "biped_drake.model.terrain",
    "ImpulsePlant": "biped_drake.sim.impulse_plant",
    "RobotModel": "biped_drake.model.robot",
    "Slope": "biped_drake.model.terrain",
    "Steps": "biped_drake.model.terrain",
    "WalkConfig": "biped_drake.config",
    "build_walking_diagram": "biped_drake.walking.diagram",
    "run_walk": "biped_drake.walking.run",
    "terrain_from_spec": "biped_drake.model.terrain",
}


def __getattr__(name: str):
    """Return a public name of the package, importing its module on first use."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'biped_drake' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


def models_dir() -> Path:
    """Return the folder holding the model files (checkout or installed wheel)."""
    here = Path(__file__).resolve().parent
    # Installed wheel first: site-packages/biped_drake/models (pyproject maps models/ there).
    # Checking site-packages/models first could pick up another distribution's folder.
    installed = here / "models"
    if (installed / "package.xml").is_file():
        return installed
    checkout = here.parent / "models"  # a checkout, plain or editable install
    if (checkout / "package.xml").is_file():
        return checkout
    raise FileNotFoundError(
        f"biped_drake models folder (with package.xml) not found in {installed} or {checkout}"
    )


def model_path(name: str = "biped20.urdf") -> Path:
    """Return the absolute path of a shipped model file, e.g. ``model_path("biped14.urdf")``."""
    path = models_dir() / name
    if not path.is_file():
        raise FileNotFoundError(f"model file {name!r} not found in {models_dir()}")
    return path
