"""Every MJCF model loads on its own and steps for a second without a MuJoCo warning."""

from __future__ import annotations

import mujoco
import pytest

from mjland.models import MODELS_DIR

_MODEL_FILES = sorted(path for path in MODELS_DIR.rglob("*.xml") if path.parent.name != "common")


@pytest.mark.parametrize("path", _MODEL_FILES, ids=lambda p: str(p.relative_to(MODELS_DIR)))
def test_model_steps_one_second_without_warnings(path):
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    if model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    while data.time < 1.0:
        mujoco.mj_step(model, data)
    counts = {mujoco.mjtWarning(i).name: data.warning[i].number for i in range(len(data.warning))}
    assert not any(counts.values()), counts


@pytest.mark.parametrize("path", _MODEL_FILES, ids=lambda p: str(p.relative_to(MODELS_DIR)))
def test_every_actuator_and_sensor_is_named(path):
    model = mujoco.MjModel.from_xml_path(str(path))
    assert all(model.actuator(i).name for i in range(model.nu))
    assert all(model.sensor(i).name for i in range(model.nsensor))


_FOLDERS = sorted(p for p in MODELS_DIR.iterdir() if p.is_dir() and any(p.glob("*.xml")))


@pytest.mark.parametrize("folder", _FOLDERS, ids=lambda p: p.name)
def test_every_model_folder_documents_its_sources(folder):
    readme = folder / "README.md"
    assert readme.is_file() and "source" in readme.read_text().lower()
