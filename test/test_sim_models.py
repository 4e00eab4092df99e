"""Building robots: what the builder adds, and models that fail to build say which file and why."""

import dataclasses

import mujoco
import numpy as np
import pytest

from closedloop_walking.core.config import ConfigError, load_robot_config
from closedloop_walking.core.robot_description import resolve_model_file
from sim_bridge.robot_builder import FEET, ModelBuildError, build_robot
from sim_bridge.simulator import Simulator
from sim_bridge.terrain import Terrain


def with_model(robot: str, **changes):
    config = load_robot_config(robot)
    return dataclasses.replace(config, model=dataclasses.replace(config.model, **changes))


def build(config, robot_file=None):
    return build_robot(config, resolve_model_file(config.model, robot_file), Terrain())


def test_only_the_soles_collide_and_the_servos_follow_the_yaml():
    config = load_robot_config("g1")
    built = build(config)
    model = built.model
    colliding = {g for g in range(model.ngeom) if model.geom_contype[g]}
    assert colliding == set(built.sole_geom_ids)
    assert model.nu == len(built.joint_names) == 29
    kp, kd = config.model.servo_kp, config.model.servo_kd
    assert np.allclose(model.actuator_gainprm[:, 0], kp)
    assert np.allclose(model.actuator_biasprm[:, 1:3], [-kp, -kd])
    assert np.allclose(model.dof_armature[6:], config.model.armature)
    assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE


def test_sole_plates_are_massless_children_of_the_feet():
    built = build(load_robot_config("jvrc1"))
    model = built.model
    for index, foot in enumerate(FEET):
        assert model.body_mass[built.sole_body_ids[index]] == 0.0
        assert model.body(built.foot_body_ids[index]).name == f"{foot[0].upper()}_ANKLE_P_S"
    assert built.mass_kg == pytest.approx(62.4)


def test_per_joint_gain_overrides():
    config = with_model(
        "jvrc1", servo_kp_per_joint={"R_KNEE": 123.0}, servo_kd_per_joint={"R_KNEE": 4.0}
    )
    built = build(config)
    knee = built.joint_names.index("R_KNEE")
    assert built.model.actuator_gainprm[knee, 0] == 123.0
    assert built.model.actuator_biasprm[knee, 2] == -4.0
    assert built.model.actuator_gainprm[knee - 1, 0] == config.model.servo_kp


def test_malformed_urdf_names_the_file(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(ModelBuildError, match=r"broken.urdf: cannot read the URDF"):
        build(load_robot_config("jvrc1"), path)


def test_mjcf_that_mujoco_refuses_names_the_file(tmp_path):
    path = tmp_path / "bad.xml"
    path.write_text("<mujoco><worldbody><geom type='wobbly'/></worldbody></mujoco>")
    with pytest.raises(ModelBuildError, match=r"bad.xml: MuJoCo cannot load it"):
        build(load_robot_config("g1"), path)


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"left_foot_body": "L_FOOT"}, "model.left_foot_body: no body 'L_FOOT'"),
        ({"imu_body": "nowhere"}, "model.imu_body: no body 'nowhere'"),
        ({"locked_joints": ("R_PINKY",)}, "model.locked_joints: no joint 'R_PINKY'"),
        ({"half_sitting": {"R_KNEES": 0.5}}, "model.half_sitting.R_KNEES: no such"),
        ({"half_sitting": {"R_KNEE": -1.0}}, "model.half_sitting: outside the joint limits"),
    ],
)
def test_inconsistent_model_section_names_file_and_key(changes, fragment):
    with pytest.raises(ModelBuildError, match=fragment) as info:
        build(with_model("jvrc1", **changes))
    assert "jvrc1.urdf" in str(info.value)


def test_model_section_validation():
    with pytest.raises(ConfigError, match="model.locked_joints: expected a list of names"):
        with_model("jvrc1", locked_joints="R_UTHUMB")
    with pytest.raises(ConfigError, match="model.half_sitting.R_KNEE: expected a number"):
        with_model("jvrc1", half_sitting={"R_KNEE": "bent"})
    with pytest.raises(ConfigError, match="model.left_sole_position_m: expected a list of 3"):
        with_model("jvrc1", left_sole_position_m=[0.0, 0.0])
    with pytest.raises(ConfigError, match="model.format: must be one of"):
        with_model("jvrc1", format="sdf")
    with pytest.raises(ConfigError, match="model.servo_kp_per_joint.R_KNEE: is a locked joint"):
        with_model(
            "jvrc1", locked_joints=("R_KNEE",), half_sitting={}, servo_kp_per_joint={"R_KNEE": 1.0}
        )


def test_simulator_reports_a_missing_model_package():
    with pytest.raises(ConfigError, match="model.description"):
        Simulator(with_model("jvrc1", description="not-installed-robot"))
