"""The external wrench against Newton-Euler: free robot, no gravity, no contacts."""

import mujoco
import numpy as np
import torch
from conftest import requires_go2

from facet_trl.envs import LeggedEnv

pytestmark = requires_go2


def _momenta(env: LeggedEnv, world: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Whole-body CoM, CoM velocity, angular momentum about the CoM, trunk CoM of one world."""
    core = env.core
    data = mujoco.MjData(core.model)
    state = core.sim.state[world]
    data.qpos[:] = state[core.sim.sl_qpos]
    data.qvel[:] = state[core.sim.sl_qvel]
    mujoco.mj_forward(core.model, data)
    mujoco.mj_subtreeVel(core.model, data)
    b = core.index.trunk_body
    return data.subtree_com[b].copy(), data.subtree_linvel[b].copy(), data.subtree_angmom[b].copy(), data.xipos[b].copy()


def _free_env() -> LeggedEnv:
    env = LeggedEnv(num_envs=2)
    model = env.core.model  # shared by every world when randomisation is off
    model.opt.gravity[:] = 0.0
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    return env


def test_constant_force_accelerates_the_whole_body_com_at_f_over_m():
    env = _free_env()
    td = env.reset()
    force = torch.tensor([[30.0, 0.0, 0.0], [0.0, -30.0, 0.0]])
    _, v0, _, _ = zip(*[_momenta(env, w) for w in range(2)])
    steps = 10
    for _ in range(steps):
        td["action"] = torch.zeros(2, 12)
        td["ext_force"] = force
        td = env.step(td)["next"]
    _, v1, _, _ = zip(*[_momenta(env, w) for w in range(2)])
    mass = float(env.core.model.body_subtreemass[env.core.index.trunk_body])
    for w in range(2):
        acc = (v1[w] - v0[w]) / (steps * env.dt)
        expected = force[w].numpy() / mass
        assert np.linalg.norm(acc - expected) <= 0.02 * np.linalg.norm(expected), (acc, expected)
    assert torch.equal(td["applied_ext_force"], force)


def test_offset_force_changes_angular_momentum_at_r_cross_f():
    env = _free_env()
    td = env.reset()
    force = torch.tensor([[0.0, 0.0, 30.0], [30.0, 0.0, 0.0]])
    offset = torch.tensor([[0.15, 0.05, 0.0], [0.0, 0.1, 0.05]])
    before = [_momenta(env, w) for w in range(2)]
    steps = 5
    for _ in range(steps):
        td["action"] = torch.zeros(2, 12)
        td["ext_force"] = force
        td["ext_force_offset"] = offset
        td = env.step(td)["next"]
    after = [_momenta(env, w) for w in range(2)]
    for w in range(2):
        torques = []
        for com, _, _, trunk_com in (before[w], after[w]):
            r = trunk_com + offset[w].numpy() - com  # from the whole-body CoM to the application point
            torques.append(np.cross(r, force[w].numpy()))
        expected = 0.5 * (torques[0] + torques[1])
        rate = (after[w][2] - before[w][2]) / (steps * env.dt)
        assert np.linalg.norm(rate - expected) <= 0.02 * np.linalg.norm(expected), (rate, expected)
    assert torch.allclose(td["applied_ext_torque"], torch.linalg.cross(offset, force, dim=-1))
