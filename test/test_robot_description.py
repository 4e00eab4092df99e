"""Model files resolved from installed packages or a path, with errors naming the key."""

import dataclasses
from pathlib import Path

import pytest

from closedloop_walking.core.config import ConfigError, available_robots, load_robot_config
from closedloop_walking.core.robot_description import (
    PACKAGE_DATA_DIRS,
    format_of,
    package_data_dir,
    resolve_model_file,
)


@pytest.mark.parametrize("robot", available_robots())
def test_every_shipped_robot_resolves_to_an_installed_model_file(robot):
    model = load_robot_config(robot).model
    description = resolve_model_file(model)
    assert description.path.is_file() and description.path.is_absolute()
    assert description.package == model.description
    expected = "urdf" if description.path.suffix == ".urdf" else "mjcf"
    assert description.format == expected == model.model_format


def test_known_packages_have_their_data_directory():
    for package, relative in PACKAGE_DATA_DIRS.items():
        assert package_data_dir(package).parts[-len(Path(relative).parts) :] == Path(relative).parts


def test_missing_package_names_the_key_and_the_fix():
    model = dataclasses.replace(load_robot_config("jvrc1").model, description="no-such-robot-pkg")
    with pytest.raises(
        ConfigError, match="model.description: package 'no-such-robot-pkg' is not installed"
    ):
        resolve_model_file(model)


def test_missing_file_in_package_names_the_key_and_the_path():
    model = dataclasses.replace(load_robot_config("jvrc1").model, file="urdf/nope.urdf")
    with pytest.raises(ConfigError, match=r"model.file: 'urdf/nope.urdf' not found in package"):
        resolve_model_file(model)


def test_empty_file_asks_for_one():
    model = dataclasses.replace(load_robot_config("jvrc1").model, file="")
    with pytest.raises(ConfigError, match="model.file: not set"):
        resolve_model_file(model)


def test_robot_file_overrides_the_package(tmp_path):
    path = tmp_path / "mine.xml"
    path.write_text("<mujoco/>")
    description = resolve_model_file(load_robot_config("jvrc1").model, path)
    assert (description.path, description.format, description.package) == (path, "mjcf", "")
    with pytest.raises(ConfigError, match="--robot-file: file not found"):
        resolve_model_file(load_robot_config("jvrc1").model, tmp_path / "absent.urdf")


def test_format_from_extension_or_declared():
    assert format_of(Path("a.URDF")) == "urdf"
    assert format_of(Path("a.xml")) == "mjcf"
    assert format_of(Path("a.model"), "urdf") == "urdf"
    with pytest.raises(ConfigError, match="model.format"):
        format_of(Path("a.model"))
