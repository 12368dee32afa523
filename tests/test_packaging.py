"""The wheel installs everything under the `mjland` namespace, models and configs included."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel_names(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(out), str(ROOT)],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    (wheel,) = out.glob("mjland-*.whl")
    return zipfile.ZipFile(wheel).namelist()


def test_wheel_puts_every_package_under_mjland(wheel_names):
    top_level = {name.split("/")[0] for name in wheel_names if not name.startswith("mjland-")}
    assert top_level == {"mjland"}


@pytest.mark.parametrize(
    "path",
    [
        "mjland/models/scenes/ship_landing.xml",
        "mjland/models/common/visual.xml",
        "mjland/models/quadrotor/quadrotor.xml",
        "mjland/models/quadrotor/README.md",
        "mjland/tasks/ship_landing/worlds.py",
        "mjland/tasks/base.py",
        "mjland/sim/airframe.py",
        "mjland/train/__init__.py",
    ],
)
def test_wheel_ships_models_and_task_modules(wheel_names, path):
    assert path in wheel_names


def test_every_model_file_in_the_tree_is_in_the_wheel(wheel_names):
    xml = {
        f"mjland/models/{p.relative_to(ROOT / 'models')}" for p in (ROOT / "models").rglob("*.xml")
    }
    assert xml <= set(wheel_names)
