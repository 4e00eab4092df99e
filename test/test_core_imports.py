"""The core layer imports neither rclpy nor mujoco, statically or at run time."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from import_check import forbidden_imports as imports_within

REPO_ROOT = Path(__file__).resolve().parents[1]
CORE_DIR = REPO_ROOT / "closedloop_walking" / "core"
FORBIDDEN = ("rclpy", "mujoco")
CORE_MODULES = sorted(
    ".".join(path.relative_to(REPO_ROOT).with_suffix("").parts).removesuffix(".__init__")
    for path in CORE_DIR.rglob("*.py")
)


def forbidden_imports(source: str, filename: str = "<source>") -> list[str]:
    """``file:line: module`` for each import of rclpy or mujoco in ``source``."""
    return imports_within(source, FORBIDDEN, filename)


@pytest.mark.parametrize(
    "source",
    [
        "import rclpy",
        "import mujoco.viewer as viewer",
        "from rclpy.node import Node",
        "def f():\n    from mujoco import MjModel\n",
        "import importlib\nimportlib.import_module('rclpy.executors')",
        "__import__('mujoco')",
    ],
)
def test_checker_flags_forbidden_imports(source):
    assert forbidden_imports(source)


@pytest.mark.parametrize(
    "source",
    ["import numpy", "from . import rclpy", "import rclpy_like", "from mujoco_free import x"],
)
def test_checker_accepts_other_imports(source):
    assert forbidden_imports(source) == []


def test_core_sources_import_no_rclpy_or_mujoco():
    assert "closedloop_walking.core.config" in CORE_MODULES
    found = []
    for path in sorted(CORE_DIR.rglob("*.py")):
        found += forbidden_imports(
            path.read_text(encoding="utf-8"), str(path.relative_to(REPO_ROOT))
        )
    assert found == []


def test_importing_core_loads_no_rclpy_or_mujoco():
    """Import every core module in a fresh interpreter, then inspect ``sys.modules``."""
    probe = (
        "import importlib, json, sys\n"
        f"modules = {CORE_MODULES!r}\n"
        "for name in modules:\n"
        "    importlib.import_module(name)\n"
        f"forbidden = {FORBIDDEN!r}\n"
        "loaded = sorted(m for m in sys.modules if m.split('.')[0] in forbidden)\n"
        "print(json.dumps({'imported': modules, 'loaded': loaded}))\n"
    )
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(REPO_ROOT), os.environ.get("PYTHONPATH", "")])
    )
    result = subprocess.run(
        [sys.executable, "-c", probe],
        cwd=REPO_ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["imported"] == CORE_MODULES
    assert report["loaded"] == []
