"""A non-editable wheel carries envs/ as sb3_adelta.envs and hyperparams/ as package data."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    # built from a copy: setuptools builds in the source's build/, which two test workers would share
    source = out / "source"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(".git", ".venv", "build", "*.egg-info", "__pycache__",
                                                                 "logs", "runs", "reproductions"))
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(source)],
        check=True,
        capture_output=True,
    )
    (path,) = out.glob("sb3_adelta-*.whl")
    return path


def test_wheel_contents(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    # every module of every subpackage, envs/ as sb3_adelta/envs and hyperparams/ as sb3_adelta/hyperparams
    sources = [p.relative_to(ROOT).as_posix() for p in (ROOT / "sb3_adelta").rglob("*.py")]
    sources += [f"sb3_adelta/{p.relative_to(ROOT).as_posix()}" for p in (ROOT / "envs").glob("*.py")]
    sources += [f"sb3_adelta/{p.relative_to(ROOT).as_posix()}" for p in (ROOT / "hyperparams").glob("*.yml")]
    assert "sb3_adelta/control/controller.py" in sources and "sb3_adelta/envs/pendulum.py" in sources
    assert sorted(set(sources) - names) == []
    assert not any(n.startswith(("envs/", "hyperparams/", "tests/")) for n in names)
    entry_points = next(n for n in names if n.endswith("entry_points.txt"))
    assert "sb3-adelta = sb3_adelta.cli:main" in zipfile.ZipFile(wheel).read(entry_points).decode()


def test_installed_wheel_works_outside_the_source_tree(wheel, tmp_path):
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)],
        check=True,
        capture_output=True,
    )
    code = (
        "import sys, gymnasium as gym\n"
        "env = gym.make('sb3_adelta:AdaptiveDeltaPendulum-v0')\n"
        "import sb3_adelta\n"
        "assert sb3_adelta.__file__.startswith(sys.argv[1]), sb3_adelta.__file__\n"
        "from sb3_adelta.cli import load_hyperparams\n"
        "assert load_hyperparams('pd', 'AdaptiveDeltaPendulum-v0')['kp'] > 0\n"
        "assert 'torch' not in sys.modules\n"
        "print(env.reset(seed=0)[0].shape)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code, str(target)],
        cwd=tmp_path,
        env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "(3,)"
