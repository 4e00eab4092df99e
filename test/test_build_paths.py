"""The three ways to install the package: colcon, ``pip install .``, and the editable install.

colcon: a copy of the files git knows (``git ls-files``) in a fresh workspace, ``colcon build``,
then ``mpc_node`` run from ``install/closedloop_walking/lib/closedloop_walking/`` with the
installed ``jvrc1.yaml``, after sourcing ``install/setup.bash`` — what ``ros2 run
closedloop_walking mpc_node --ros-args --params-file ...`` does on a ROS install. The node
must answer on ``/diagnostics`` for the robot named in that file, from the installed code.

pip: the wheel ``pip install .`` would build, installed into a temporary prefix: console
scripts in ``<prefix>/bin``, robot files in ``<prefix>/share/closedloop_walking/config``
(where :func:`closedloop_walking.core.config.config_dir` looks for them last). The editable
install of ``make setup`` is what every other test runs (config from the source checkout:
test_config).
"""

import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from dds_isolation import dds_settings
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from closedloop_walking.nodes import messages as m

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

REPO_ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "closedloop_walking"
EXECUTABLES = {"closedloop-walking", "mpc_node", "recorder_node"}
TIMEOUT_S = 60.0
COLCON = Path(sys.executable).with_name("colcon")


def tracked_copy(destination: Path) -> Path:
    """The work tree's files that git does not ignore, copied into ``destination``.

    In CI that is the fresh clone; in a work tree, new files not yet added count too, so that
    the copy is the code the rest of the suite runs (the editable install).
    """
    command = ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"]
    files = subprocess.run(command, cwd=REPO_ROOT, capture_output=True, check=True).stdout
    files = files.split(b"\0")
    for name in filter(None, (f.decode() for f in files)):
        if not (REPO_ROOT / name).is_file():
            continue  # deleted in the work tree
        target = destination / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO_ROOT / name, target)
    return destination


def bare_env(**extra: str) -> dict[str, str]:
    """The environment without a sourced ROS/colcon install (and rclpy's HOME)."""
    env = {k: v for k, v in os.environ.items() if k not in ("AMENT_PREFIX_PATH", "PYTHONPATH")}
    env.setdefault("HOME", str(REPO_ROOT / "log" / "home"))
    return {**env, **extra}


def robot_files(config: Path) -> dict[str, bytes]:
    """``{name: bytes}`` of ``config/robots`` (of the copy: others may edit the work tree)."""
    return {p.name: p.read_bytes() for p in sorted((config / "robots").glob("*"))}


@pytest.fixture(scope="module")
def colcon_install(tmp_path_factory):
    if not COLCON.exists():
        pytest.fail(f"{COLCON} is missing: run `make setup` (colcon-core is in requirements.lock)")
    workspace = tmp_path_factory.mktemp("colcon_ws")
    tracked_copy(workspace / "src" / PACKAGE)
    result = subprocess.run(
        [str(COLCON), "build"],
        cwd=workspace,
        env=bare_env(),
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return workspace / "install"


def sourced(install: Path, command: str) -> list[str]:
    return ["bash", "-c", f"source {shlex.quote(str(install / 'setup.bash'))} && {command}"]


def test_colcon_puts_executables_in_lib_and_configs_in_share(colcon_install):
    prefix = colcon_install / PACKAGE
    lib = prefix / "lib" / PACKAGE
    assert {p.name for p in lib.iterdir()} >= EXECUTABLES
    assert all(os.access(lib / name, os.X_OK) for name in EXECUTABLES)
    share = prefix / "share" / PACKAGE
    source = colcon_install.parent / "src" / PACKAGE
    assert robot_files(share / "config") == robot_files(source / "config")
    assert set(robot_files(share / "config")) >= {"jvrc1.yaml", "rhps1.yaml"}
    assert (share / "package.xml").read_bytes() == (source / "package.xml").read_bytes()
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / PACKAGE).is_file()


def test_sourced_install_imports_the_installed_package_and_config(colcon_install):
    probe = (
        "from closedloop_walking.core.config import config_dir; import closedloop_walking; "
        "print(closedloop_walking.__file__); print(config_dir())"
    )
    result = subprocess.run(
        sourced(colcon_install, f"{shlex.quote(sys.executable)} -c {shlex.quote(probe)}"),
        cwd=colcon_install.parent,
        env=bare_env(),
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
    )
    assert result.returncode == 0, result.stderr
    module, config = result.stdout.split()
    prefix = colcon_install / PACKAGE
    assert Path(module).is_relative_to(prefix / "lib")
    assert Path(config) == prefix / "share" / PACKAGE / "config"


class DiagnosticsListener:
    """A node of the test process collecting ``(name, hardware_id)`` from /diagnostics."""

    def __init__(self):
        self.context = Context()
        rclpy.init(args=[], context=self.context)
        self.node = Node("build_paths_test", context=self.context, enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.seen: list[tuple[str, str]] = []
        self.node.create_subscription(
            DiagnosticArray,
            m.DIAGNOSTICS_TOPIC,
            lambda msg: self.seen.extend((s.name, s.hardware_id) for s in msg.status),
            m.OUTPUT_QOS,
        )

    def spin_until(self, condition, process: subprocess.Popen, log: Path) -> None:
        deadline = time.monotonic() + TIMEOUT_S
        while not condition():
            text = log.read_text(encoding="utf-8", errors="replace")
            assert process.poll() is None, f"the node exited:\n{text}"
            assert time.monotonic() < deadline, f"nothing on /diagnostics:\n{text}"
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def test_installed_mpc_node_runs_with_the_installed_params_file(
    colcon_install, tmp_path, monkeypatch
):
    dds = dds_settings(160, tmp_path / "ros_log")
    for key, value in dds.items():
        monkeypatch.setenv(key, value)
    prefix = colcon_install / PACKAGE
    executable = prefix / "lib" / PACKAGE / "mpc_node"
    params = prefix / "share" / PACKAGE / "config" / "robots" / "jvrc1.yaml"
    command = f"exec {shlex.quote(str(executable))} --ros-args --params-file {params}"
    log = tmp_path / "mpc_node.stderr"
    listener = DiagnosticsListener()
    with log.open("wb") as stderr:
        process = subprocess.Popen(
            sourced(colcon_install, command),
            cwd=tmp_path,
            env=bare_env(**dds),
            stdin=subprocess.DEVNULL,
            stdout=stderr,
            stderr=stderr,
        )
    try:
        listener.spin_until(
            lambda: any(n.startswith("mpc_node") and h == "jvrc1" for n, h in listener.seen),
            process,
            log,
        )
        os.kill(process.pid, signal.SIGINT)
        assert process.wait(timeout=TIMEOUT_S) == 0
    finally:
        if process.poll() is None:
            os.kill(process.pid, signal.SIGKILL)
            process.wait(timeout=TIMEOUT_S)
        listener.close()
    text = log.read_text(encoding="utf-8")
    assert "IS-MPC for jvrc1 ready" in text and "Traceback" not in text


def run(command: list, cwd: Path | None = None) -> str:
    result = subprocess.run(
        [str(c) for c in command],
        cwd=cwd,
        env=bare_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout


def test_pip_install_puts_scripts_in_bin_and_configs_in_share(tmp_path):
    """``pip install .`` into a fresh venv; pip runs on it with ``--python``, so that the
    shared venv is never touched (a ``--prefix`` install would uninstall its editable copy).
    The fresh venv borrows the dependencies of the running one through a ``.pth`` file."""
    source = tracked_copy(tmp_path / "src")
    venv = tmp_path / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", venv])
    python = venv / "bin" / "python"
    site = Path(
        run([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"]).strip()
    )
    borrowed = [p for p in sys.path if p.endswith("site-packages")]  # no source checkout
    (site / "dependencies.pth").write_text("\n".join(borrowed) + "\n", encoding="utf-8")
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q", "--python", python]
    run([*pip, "install", "--no-deps", "--no-build-isolation", "--no-index", source])
    assert {p.name for p in (venv / "bin").iterdir()} >= EXECUTABLES
    config = venv / "share" / PACKAGE / "config"
    assert robot_files(config) == robot_files(source / "config")
    assert "jvrc1.yaml" in robot_files(config)
    probe = (
        "from closedloop_walking.core.config import config_dir; import closedloop_walking; "
        "print(closedloop_walking.__file__); print(config_dir())"
    )
    module, config = run([python, "-c", probe], cwd=tmp_path).split()
    assert Path(module).is_relative_to(site)
    assert Path(config) == venv / "share" / PACKAGE / "config"
    assert "usage:" in run([venv / "bin" / "closedloop-walking", "--help"], cwd=tmp_path)
