"""Packaging: the model files are found from a checkout and from a regular (non-editable) install.

The wheel test builds a wheel of a copy of the checkout (offline: no build isolation, no index),
installs it into a fresh venv that borrows this venv's site-packages for drake/numpy (a `.pth`
line; `.pth` files inside that folder, e.g. an editable install's finder, are not processed),
and from a folder outside the checkout parses every shipped model with pydrake's Parser.
"""

import json
import os
import shutil
import site
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

import biped_drake
from biped_drake import model_path, models_dir

ROOT = Path(__file__).resolve().parents[1]

# Runs inside the fresh venv; prints one JSON line describing what it found and parsed.
PROBE = textwrap.dedent(
    """
    import json, sys, sysconfig
    from pathlib import Path

    import biped_drake
    from biped_drake import model_path, models_dir
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    out = {
        "purelib": str(Path(sysconfig.get_paths()["purelib"]).resolve()),
        "package_file": str(Path(biped_drake.__file__).resolve()),
        "models_dir": str(models_dir()),
        "models": {},
    }
    for name in sys.argv[1:]:
        plant = MultibodyPlant(0.0)
        parser = Parser(plant)
        parser.package_map().AddPackageXml(str(models_dir() / "package.xml"))
        # Through package:// as users will write it; model_path() must give the same file.
        instances = parser.AddModelsFromUrl(f"package://biped_drake/{name}")
        plant.Finalize()
        out["models"][name] = {
            "path": str(model_path(name)),
            "package_path": parser.package_map().GetPath("biped_drake"),
            "num_instances": len(instances),
            "num_bodies": plant.num_bodies(),
            "num_positions": plant.num_positions(),
            "num_velocities": plant.num_velocities(),
            "total_mass": plant.CalcTotalMass(plant.CreateDefaultContext()),
        }
    print(json.dumps(out))
    """
)


def _run(cmd: list[str], **kwargs) -> subprocess.CompletedProcess:
    """Run cmd, failing the test with its output when it exits non-zero."""
    proc = subprocess.run(cmd, capture_output=True, text=True, **kwargs)
    assert proc.returncode == 0, (
        f"command failed ({proc.returncode}): {' '.join(map(str, cmd))}\n"
        f"--- stdout ---\n{proc.stdout}\n--- stderr ---\n{proc.stderr}"
    )
    return proc


def _shipped_files() -> list[str]:
    """Return the checkout's model files (relative to models/) that the wheel must contain."""
    folder = ROOT / "models"
    return sorted(
        p.relative_to(folder).as_posix()
        for p in folder.rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"
    )


def _parsable_models() -> list[str]:
    """Return the checkout's top-level model files (URDF/SDF) to parse after install."""
    return sorted(
        p.name for p in (ROOT / "models").iterdir() if p.suffix in (".urdf", ".sdf") and p.is_file()
    )


def _parse_here(name: str) -> dict:
    """Return the counts and mass of the checkout's copy of a model (the reference)."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)
    instances = Parser(plant).AddModels(str(ROOT / "models" / name))
    plant.Finalize()
    return {
        "num_instances": len(instances),
        "num_bodies": plant.num_bodies(),
        "num_positions": plant.num_positions(),
        "num_velocities": plant.num_velocities(),
        "total_mass": plant.CalcTotalMass(plant.CreateDefaultContext()),
    }


def test_models_dir_in_checkout_is_the_top_level_models_folder():
    """From a checkout (editable install or plain), models_dir() is <checkout>/models."""
    assert Path(biped_drake.__file__).resolve().parent == ROOT / "biped_drake"
    assert models_dir() == ROOT / "models"
    assert (models_dir() / "package.xml").is_file()
    assert model_path("box.urdf") == ROOT / "models" / "box.urdf"


def test_model_path_missing_file_raises_naming_it():
    """model_path() of a file that does not exist raises FileNotFoundError naming the file."""
    with pytest.raises(FileNotFoundError, match="no_such_robot.urdf"):
        model_path("no_such_robot.urdf")


def test_wheel_install_ships_and_finds_models(tmp_path):
    """A non-editable install of the wheel finds and parses every model inside site-packages."""
    names = _parsable_models()
    assert "box.urdf" in names, "models/box.urdf is the minimal model every install must ship"

    # 1. A copy of the sources (building in the checkout would leave build/ and a stale
    #    build/lib that could hide a missing file).
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        if (ROOT / name).is_file():
            shutil.copy2(ROOT / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for folder in ("biped_drake", "models"):
        shutil.copytree(ROOT / folder, src / folder, ignore=ignore)

    # 2. The wheel, offline: this venv's setuptools, no index.
    dist = tmp_path / "dist"
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check"]
    _run([*pip, "wheel", "--no-deps", "--no-build-isolation", "--no-index", "-w", dist, src])
    (wheel,) = dist.glob("biped_drake-*.whl")
    with zipfile.ZipFile(wheel) as zf:
        members = set(zf.namelist())
        (meta_name,) = [m for m in members if m.endswith(".dist-info/METADATA")]
        metadata = zf.read(meta_name).decode()
    missing = [f for f in _shipped_files() if f"biped_drake/models/{f}" not in members]
    assert not missing, f"model files not shipped in {wheel.name}: {missing}"
    requires = [line for line in metadata.splitlines() if line.startswith("Requires-Dist:")]
    for dep in ("drake", "numpy", "matplotlib"):
        assert any(line.split()[1].startswith(dep) for line in requires), (dep, requires)

    # 3. A fresh venv that borrows this venv's site-packages (drake, numpy) via a .pth line.
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv])
    fresh_py = venv / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["PYTHONNOUSERSITE"] = "1"
    purelib_cmd = "import sysconfig; print(sysconfig.get_paths()['purelib'])"
    purelib = Path(_run([fresh_py, "-c", purelib_cmd], env=env).stdout.strip())
    (purelib / "borrowed_project_site.pth").write_text(
        "".join(f"{p}\n" for p in site.getsitepackages())
    )

    # 4. Install the wheel (not editable) with this venv's pip into the fresh venv.
    _run([*pip, "--python", fresh_py, "install", "--no-deps", "--no-index", wheel], env=env)

    # 5. From a folder outside the checkout, find and parse every model.
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    probe = _run([fresh_py, "-c", PROBE, *names], cwd=elsewhere, env=env)
    found = json.loads(probe.stdout.strip().splitlines()[-1])

    site_dir = Path(found["purelib"])
    assert site_dir == purelib.resolve()
    assert Path(found["package_file"]) == site_dir / "biped_drake" / "__init__.py"
    assert Path(found["models_dir"]) == site_dir / "biped_drake" / "models"
    assert set(found["models"]) == set(names)
    for name, got in found["models"].items():
        assert Path(got["path"]) == site_dir / "biped_drake" / "models" / name
        assert Path(got["package_path"]).resolve() == site_dir / "biped_drake" / "models"
        assert Path(got["path"]).read_bytes() == (ROOT / "models" / name).read_bytes(), name
        want = _parse_here(name)
        for key in ("num_instances", "num_bodies", "num_positions", "num_velocities"):
            assert got[key] == want[key], (name, key, got[key], want[key])
        # Same file parsed by the same Drake: the masses agree to the last bit.
        assert got["total_mass"] == want["total_mass"], name
        assert got["num_instances"] >= 1 and got["total_mass"] > 0.0, name
    if (ROOT / "models" / "biped20.urdf").is_file():
        assert "biped20.urdf" in found["models"]


def test_precompile_runs_the_kernels_and_reports():
    """`python -m biped_drake.precompile` (run by scripts/setup_venv.sh) exits 0 and says so."""
    proc = subprocess.run(
        [sys.executable, "-m", "biped_drake.precompile"],
        capture_output=True,
        text=True,
        timeout=600,  # a cold numba cache compiles for about a minute on this machine
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "numba kernels compiled and cached in" in proc.stderr
