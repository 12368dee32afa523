"""The code's layers: import-linter's contract over the installed layout, and imports on top.

The source tree maps `tasks/`, `train/` and `models/` to `mjland.tasks`, `mjland.train` and
`mjland.models` (setuptools package-dir), which import-linter cannot follow; the test lays the
package out as a wheel installs it, in a temporary folder, and lints that.
"""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
_MAPPED = {"tasks": "tasks", "train": "train", "models": "models"}  # mjland.<name> <- <folder>
# Imports that may sit inside a function: optional extras, and PyOpenGL, which binds its
# platform when first imported (after mjland.render has chosen the backend).
_LAZY = (
    "ray",
    "torchrl.collectors.distributed",
    "torchrl.record.loggers",
    "OpenGL",
    "warp",
    "mujoco_warp",
)
_SOURCES = ("mjland", "tasks", "train", "models")
# The command line imports the torch-side layers inside the commands that use them, so that
# its help, `mjland tasks` and its argument checks answer without loading torch.
_DEFERRED = {"mjland/cli.py": ("mjland.evaluation", "mjland.policies", "mjland.train")}


def _installed_layout(folder: Path) -> Path:
    package = folder / "mjland"
    ignore = shutil.ignore_patterns("__pycache__", "pretrained", "results", "*.xml", "*.png")
    shutil.copytree(ROOT / "mjland", package, ignore=ignore)
    for name, source in _MAPPED.items():
        shutil.copytree(ROOT / source, package / name, ignore=ignore)
    return folder


def test_the_layers_contract_holds(tmp_path):
    layout = _installed_layout(tmp_path / "layout")
    lint = Path(sys.executable).parent / "lint-imports"
    if not lint.exists():
        pytest.skip("import-linter is not installed (pip install -e '.[test]')")
    result = subprocess.run(
        [str(lint), "--no-cache", "--config", str(ROOT / "pyproject.toml")],
        cwd=layout,
        env={"PYTHONPATH": str(layout), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "1 kept, 0 broken" in result.stdout, result.stdout


def _function_imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text())
    found = []
    for function in ast.walk(tree):
        if isinstance(function, ast.FunctionDef | ast.AsyncFunctionDef):
            for node in ast.walk(function):
                if isinstance(node, ast.Import):
                    found += [(node.lineno, alias.name) for alias in node.names]
                elif isinstance(node, ast.ImportFrom):  # each name: from mjland import train
                    found += [(node.lineno, f"{node.module}.{alias.name}") for alias in node.names]
    return found


@pytest.mark.parametrize("source", _SOURCES)
def test_imports_sit_at_the_top_except_optional_ones(source):
    offenders = []
    for path in sorted((ROOT / source).rglob("*.py")):
        lines = path.read_text().splitlines()
        deferred = _DEFERRED.get(str(path.relative_to(ROOT)), ())
        for line, module in _function_imports(path):
            lazy = module.startswith(_LAZY + deferred)
            explained = "#" in lines[line - 1] or "#" in lines[line - 2]
            if not (lazy and explained):
                offenders.append(f"{path.relative_to(ROOT)}:{line} imports {module}")
    assert not offenders, "\n".join(offenders)
