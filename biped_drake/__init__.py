"""biped_drake: Fujimoto & Kawamura (1998) force-interaction biped as a Drake diagram."""

from pathlib import Path

__all__ = ["model_path", "models_dir"]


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
