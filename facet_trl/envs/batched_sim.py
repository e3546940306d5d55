"""N independent MuJoCo worlds stepped together, with no per-world Python loop.

One control step is one call of ``mujoco.rollout`` on a persistent thread pool: every
world runs ``substeps`` physics steps with its own per-substep controls (PD targets) and
its own applied wrench on the trunk. States live in one ``[N, nstate]`` array
(``mjSTATE_FULLPHYSICS``); each world may have its own ``MjModel`` (domain
randomisation) or all share one.

Determinism: the rollout's per-thread ``MjData`` would otherwise carry one world's
solver warm start into another (depending on thread scheduling), so every world is
given its own warm start: the acceleration of its previous physics substep, recovered
from the recorded states. Same seed and thread count, same trajectories.

MuJoCo records ``sensordata`` inside ``mj_step`` before integrating, so the sensors of
substep k describe the state at the *start* of substep k (contact forces of that
substep, foot positions one substep old).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import mujoco
import numpy as np
from mujoco import rollout

_FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS
_CONTROL = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED


class BatchedSim:
    """Batched physics for ``num_worlds`` copies of ``model``.

    Args:
        model: the compiled model every world starts from.
        num_worlds: N.
        substeps: physics steps per :meth:`step`.
        num_threads: rollout pool threads (0 runs on the calling thread).
    """

    def __init__(self, model: mujoco.MjModel, num_worlds: int, substeps: int, num_threads: int):
        self.model = model
        self.num_worlds = num_worlds
        self.substeps = substeps
        self.models: list[mujoco.MjModel] = [model] * num_worlds
        self._pool = rollout.Rollout(nthread=num_threads)
        self._datas = [mujoco.MjData(model) for _ in range(max(1, num_threads))]
        self.nstate = mujoco.mj_stateSize(model, _FULL)
        self.nsensor = model.nsensordata
        nq, nv = model.nq, model.nv
        # FULLPHYSICS layout: time, qpos, qvel, act, ...
        self.sl_qpos = slice(1, 1 + nq)
        self.sl_qvel = slice(1 + nq, 1 + nq + nv)
        self._state0 = np.zeros(self.nstate)
        mujoco.mj_getState(model, mujoco.MjData(model), self._state0, _FULL)
        self.state = np.tile(self._state0, (num_worlds, 1))
        self.warmstart = np.zeros((num_worlds, nv))
        self.control = np.zeros((num_worlds, substeps, model.nu + 6 * model.nbody))
        self.out_state = np.zeros((num_worlds, substeps, self.nstate))
        self.out_sensor = np.zeros((num_worlds, substeps, self.nsensor))

    def make_private_models(self) -> None:
        """Give every world its own model copy (for per-world parameters)."""
        self.models = [copy.copy(self.model) for _ in range(self.num_worlds)]

    def ctrl_view(self) -> np.ndarray:
        """[N, substeps, nu] view of the next step's actuator controls."""
        return self.control[:, :, : self.model.nu]

    def xfrc_view(self, body: int) -> np.ndarray:
        """[N, substeps, 6] view of the next step's applied wrench (force, torque) on ``body``."""
        start = self.model.nu + 6 * body
        return self.control[:, :, start : start + 6]

    def step(self) -> None:
        """Advance every world by ``substeps`` physics steps with the current controls."""
        self._pool.rollout(
            self.models,
            self._datas,
            self.state,
            self.control,
            control_spec=int(_CONTROL),
            skip_checks=True,
            nstep=self.substeps,
            initial_warmstart=self.warmstart,
            state=self.out_state,
            sensordata=self.out_sensor,
        )
        previous = self.out_state[:, -2, self.sl_qvel] if self.substeps > 1 else self.state[:, self.sl_qvel]
        self.warmstart[:] = (self.out_state[:, -1, self.sl_qvel] - previous) / self.model.opt.timestep
        self.state[:] = self.out_state[:, -1]

    def sense(self, worlds: np.ndarray) -> np.ndarray:
        """Sensor values [len(worlds), nsensor] of ``worlds`` at their current state (nothing advances)."""
        n = len(worlds)
        out_state = np.zeros((n, 1, self.nstate))
        out_sensor = np.zeros((n, 1, self.nsensor))
        self._pool.rollout(
            [self.models[i] for i in worlds],
            self._datas,
            np.ascontiguousarray(self.state[worlds]),
            np.zeros((n, 1, self.control.shape[-1])),
            control_spec=int(_CONTROL),
            skip_checks=True,
            nstep=1,
            initial_warmstart=np.zeros((n, self.model.nv)),
            state=out_state,
            sensordata=out_sensor,
        )
        return out_sensor[:, 0]

    def set_state(self, worlds: np.ndarray | Sequence[int], qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Put ``worlds`` at (qpos, qvel) with time 0 and a cold solver warm start."""
        self.state[worlds] = self._state0
        self.state[worlds, self.sl_qpos] = qpos
        self.state[worlds, self.sl_qvel] = qvel
        self.warmstart[worlds] = 0.0

    def close(self) -> None:
        if self._pool.rollout_ is not None:
            self._pool.close()
