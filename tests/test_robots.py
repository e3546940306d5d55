"""The robot registry and the model the builder makes from Menagerie."""

import mujoco
import numpy as np
import pytest
from conftest import requires_go2

from facet_trl.config import ConfigError
from facet_trl.envs import get_robot
from facet_trl.envs.contact import CONTACT_PRESETS, get_contact_preset
from facet_trl.envs.model_builder import ModelLoadError, build_model
from facet_trl.envs.robots import register_robot


def test_unknown_robot_names_the_known_ones():
    with pytest.raises(ConfigError, match=r"unknown robot 'g3' \(known: go2"):
        get_robot("g3")
    with pytest.raises(ConfigError, match="already registered"):
        register_robot(get_robot("go2"))


def test_robot_data_is_validated():
    import dataclasses

    with pytest.raises(ConfigError, match="kp has 11 entries"):
        dataclasses.replace(get_robot("go2"), kp=(25.0,) * 11)


@requires_go2
def test_go2_model_has_position_servos_in_policy_order():
    robot = get_robot("go2")
    model, index = build_model(robot, get_contact_preset("pgs"))
    assert model.opt.timestep == pytest.approx(0.005)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, model.actuator_trnid[a, 0]) for a in range(model.nu)]
    assert names == list(robot.joint_names)
    np.testing.assert_allclose(model.actuator_gainprm[:, 0], robot.kp)
    np.testing.assert_allclose(model.actuator_biasprm[:, 1:3], -np.stack([robot.kp, robot.kd], -1))
    np.testing.assert_allclose(model.actuator_forcerange[:, 1], robot.torque_limits)
    np.testing.assert_allclose(model.dof_damping[index.joint_dof], 0.1)
    # the hip cylinders are gone, no mesh geoms remain in the simulation model, feet win friction
    hips = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{leg}_hip") for leg in ("FL", "FR", "RL", "RR")]
    assert not np.isin(model.geom_bodyid, hips).any()
    assert model.nmesh == 0 and model.ntex == 0
    assert (model.geom_priority[index.foot_geoms] == 1).all()
    assert (model.geom_friction[index.foot_geoms, 0] == 2.0).all()
    assert (model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_AUTORESET)


@requires_go2
@pytest.mark.parametrize("preset", sorted(CONTACT_PRESETS))
def test_contact_presets_compile(preset):
    settings = CONTACT_PRESETS[preset]
    model, index = build_model(get_robot("go2"), settings)
    assert (model.geom_condim[index.foot_geoms] == settings.foot_condim).all()
    assert model.opt.impratio == settings.impratio


@requires_go2
def test_visual_model_keeps_meshes():
    model, _ = build_model(get_robot("go2"), get_contact_preset("pgs"), visual=True)
    assert model.nmesh > 0


def test_missing_model_error_tells_how_to_fix(monkeypatch, tmp_path):
    monkeypatch.setenv("MENAGERIE_ROOT", str(tmp_path))
    with pytest.raises(ModelLoadError, match="MENAGERIE_ROOT"):
        build_model(get_robot("go2"), get_contact_preset("pgs"))
