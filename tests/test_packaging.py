"""The wheel carries the data folders: a non-editable install, run from elsewhere, finds them."""

from __future__ import annotations

import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_installed_in_fresh_venv_finds_every_profile_and_scene(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(wheels), str(REPO)], check=True, capture_output=True)
    wheel = next(wheels.glob("animajaw-*.whl"))
    env_dir = tmp_path / "venv"
    # the runtime dependencies come from this interpreter's site-packages; animajaw itself
    # only from the wheel (the venv's own site-packages come first on sys.path)
    venv.create(env_dir, with_pip=True, system_site_packages=True)
    py = env_dir / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "--no-deps", "-q", str(wheel)], check=True,
                   capture_output=True)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    script = (
        "import animajaw, json, sys\n"
        "from animajaw.profiles import available_profiles, get_profile\n"
        "from animajaw.resources import data_dir\n"
        "keys = sorted(available_profiles())\n"
        "for k in keys: get_profile(k)\n"
        "print(json.dumps({'module': animajaw.__file__, 'profiles': keys,\n"
        "                  'sim': sorted(p.name for p in data_dir('sim').iterdir())}))\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    out = subprocess.run([str(py), "-c", script], cwd=elsewhere, check=True, capture_output=True,
                         text=True, env=env)
    import json

    found = json.loads(out.stdout)
    assert str(env_dir) in found["module"], f"animajaw imported from {found['module']}, not the wheel"
    expected = sorted(p.stem for p in (REPO / "firmware_profiles").glob("*.toml"))
    assert found["profiles"] == expected
    assert {"rigs", "motions"} <= set(found["sim"])
    cli = subprocess.run([str(env_dir / "bin" / "animajaw"), "profiles"], cwd=elsewhere,
                         capture_output=True, text=True, env=env)
    assert cli.returncode == 0, cli.stderr
    for key in expected:
        assert key in cli.stdout.lower()


def test_the_readme_names_every_shipped_rig_and_profile():
    """What ships and what the README lists agree (it once listed three of the four rigs)."""
    from animajaw.kinematics.rigfile import available_rigs
    from animajaw.profiles.registry import available_profiles

    readme = (REPO / "README.md").read_text(encoding="utf-8")
    shipped = available_rigs() + sorted(available_profiles())
    assert len(available_rigs()) >= 4
    missing = [name for name in shipped if f"`{name}`" not in readme]
    assert not missing, f"the README does not name {missing}"
