"""``facet-trl play``: a policy in MuJoCo's viewer, in real time, steered from the keyboard and the mouse.

Dragging the robot (double-click a body, then Ctrl + right-drag) applies MuJoCo's
perturbation force; it enters the policy's world as an external force on the trunk
(:class:`~facet_trl.transforms.user_force.UserForce`), so the robot and its reference
model respond as to any push. Keys:

====================  =====================================================
``1`` / ``2`` / ``3``  position / velocity / compliant mode
``↑`` / ``↓``          forward velocity ±0.1 m/s (velocity) or setpoint ±0.2 m (position)
``←`` / ``→``          target yaw ±0.3 rad
``=`` / ``-``          Kp ±2 N/m
``M``                  virtual mass 1 → 2 → 4 kg
====================  =====================================================

``--record out.gif`` renders a scripted scene offscreen instead (walk, lateral push,
compliant mode) with the same stepping: no display needed (``MUJOCO_GL=egl``).
"""

from __future__ import annotations

import dataclasses
import logging
import pathlib
import time

import mujoco
import numpy as np
import torch

from facet_trl.eval.policies import EvalPolicy, deterministic
from facet_trl.transforms import ExternalForces, FixedCommand, ImpedanceCommand, ScriptedForce
from facet_trl.transforms.user_force import UserForce

log = logging.getLogger(__name__)

KEY_UP, KEY_DOWN, KEY_LEFT, KEY_RIGHT = 265, 264, 263, 262  # GLFW key codes
MASSES = (1.0, 2.0, 4.0)


@dataclasses.dataclass
class CommandState:
    """What the keys change; :meth:`fixed` is the command it means."""

    mode: str = "velocity"
    kp: float = 16.0
    mass: float = 1.0
    velocity: float = 0.5
    offset: float = 0.0
    yaw: float = 0.0

    def fixed(self) -> FixedCommand:
        return FixedCommand(self.mode, kp=max(self.kp, 1.0), mass=self.mass, velocity=(self.velocity, 0.0),
                            offset=(self.offset, 0.0), yaw_offset=self.yaw)

    def key(self, code: int) -> bool:
        """Apply key ``code``; True if the command changed."""
        modes = {ord("1"): "position", ord("2"): "velocity", ord("3"): "compliant"}
        if code in modes:
            self.mode = modes[code]
        elif code == KEY_UP:
            self.velocity, self.offset = (self.velocity + 0.1, self.offset) if self.mode == "velocity" else (self.velocity, self.offset + 0.2)
        elif code == KEY_DOWN:
            self.velocity, self.offset = (self.velocity - 0.1, self.offset) if self.mode == "velocity" else (self.velocity, self.offset - 0.2)
        elif code == KEY_LEFT:
            self.yaw += 0.3
        elif code == KEY_RIGHT:
            self.yaw -= 0.3
        elif code == ord("="):
            self.kp = min(self.kp + 2.0, 40.0)
        elif code == ord("-"):
            self.kp = max(self.kp - 2.0, 2.0)
        elif code == ord("M"):
            self.mass = MASSES[(MASSES.index(self.mass) + 1) % len(MASSES)] if self.mass in MASSES else 1.0
        else:
            return False
        return True

    def text(self, force: np.ndarray) -> tuple[str, str]:
        target = f"v {self.velocity:+.1f} m/s" if self.mode == "velocity" else f"setpoint {self.offset:+.1f} m"
        return ("mode\nKp / Kd\nmass\ntarget\nyaw\npush", f"{self.mode}\n{self.kp:.0f} / {2 * self.kp ** 0.5:.1f}\n"
                f"{self.mass:.0f} kg\n{target}\n{self.yaw:+.1f} rad\n{np.linalg.norm(force):.0f} N")


class PlaySession:
    """One robot of ``policy``'s env, stepped with the policy, mirrored into an ``MjData`` for display."""

    def __init__(self, policy: EvalPolicy, seed: int = 0):
        self.policy = policy
        self.env = policy.make_env(1, {"env": {"max_episode_steps": 10**8}}, seed=seed)
        index = self.env.index_of(ExternalForces)
        self.user = UserForce(1)
        self.env.insert_transform(index, self.user)
        self.command = self.env.transform_of(ImpedanceCommand)
        self.forces = self.env.transform_of(ExternalForces)
        core = self.env.base_env.core
        self.model, self.sim = core.model, core.sim
        self.data = mujoco.MjData(self.model)
        self.trunk = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, core.robot.trunk_body)
        self.state = CommandState()
        self.command.set_fixed(self.state.fixed())
        self.td = self.env.reset()
        self.dt = self.env.base_env.dt
        self.sync_display()

    def set_command(self) -> None:
        self.command.set_fixed(self.state.fixed())

    @torch.no_grad()
    def step(self, push: np.ndarray | None = None, display: bool = True) -> None:
        """One control step with ``push`` (N, world frame) on the trunk; ``display``: mirror it into :attr:`data`."""
        self.user.set(torch.zeros(3) if push is None else torch.as_tensor(push, dtype=torch.float32))
        with deterministic():
            self.td = self.policy(self.td)
        _, self.td = self.env.step_and_maybe_reset(self.td)
        if display:
            self.sync_display()

    def sync_display(self) -> None:
        mujoco.mj_setState(self.model, self.data, self.sim.state[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
        mujoco.mj_forward(self.model, self.data)

    def close(self) -> None:
        self.env.close()


def scene_option() -> mujoco.MjvOption:
    opt = mujoco.MjvOption()
    opt.geomgroup[:] = 1  # the simulation model keeps collision geometry only (Menagerie's group 3)
    return opt


def interactive(session: PlaySession) -> None:
    import mujoco.viewer

    changed = []
    viewer = mujoco.viewer.launch_passive(session.model, session.data, key_callback=lambda code: changed.append(code))
    viewer.opt.geomgroup[:] = 1
    viewer.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    viewer.cam.trackbodyid = session.trunk
    log.info("playing %s: keys 1/2/3 mode, arrows target, =/- Kp, M mass; Ctrl + right-drag pushes", session.policy.name)
    push = np.zeros(3)
    while viewer.is_running():
        start = time.perf_counter()
        with viewer.lock():
            while changed:
                if session.state.key(changed.pop(0)):
                    session.set_command()
            session.data.xfrc_applied[:] = 0.0
            mujoco.mjv_applyPerturbForce(session.model, session.data, viewer.perturb)
            push = session.data.xfrc_applied[:, :3].sum(0).copy()
        session.step(push, display=False)
        with viewer.lock():  # the viewer thread reads data: write it only under its lock
            session.sync_display()
            viewer.set_texts((mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos.mjGRID_TOPLEFT, *session.state.text(push)))
        viewer.sync()
        time.sleep(max(0.0, session.dt - (time.perf_counter() - start)))
    viewer.close()


def record(session: PlaySession, path: pathlib.Path, seconds: float = 6.0, width: int = 320, height: int = 240,
           fps: int = 25) -> int:
    """Render the scripted scene offscreen into ``path`` (.gif, or .mp4 with imageio installed); returns the frame count.

    Scene: walk forward at 0.8 m/s, a 150 N lateral push at 2 s, compliant mode from 4 s."""
    renderer = mujoco.Renderer(session.model, height, width)
    camera = mujoco.MjvCamera()
    camera.type, camera.trackbodyid, camera.distance, camera.elevation = mujoco.mjtCamera.mjCAMERA_TRACKING, session.trunk, 2.0, -20.0
    option = scene_option()
    session.state.velocity = 0.8
    session.set_command()
    session.forces.set_script(ScriptedForce("impulse", start=2.0, duration=0.5, vector=(0.0, 150.0, 0.0)))
    every = max(1, round(1.0 / (fps * session.dt)))
    frames = []
    for k in range(int(seconds / session.dt)):
        if k == int(4.0 / session.dt):
            session.state.mode = "compliant"
            session.set_command()
        session.step()
        if k % every == 0:
            renderer.update_scene(session.data, camera, option)
            frames.append(renderer.render().copy())
    renderer.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".gif":
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    elif path.suffix == ".mp4":
        try:
            import imageio.v3 as iio
        except ImportError as err:
            raise RuntimeError("--record .mp4 needs imageio with ffmpeg (pip install imageio[ffmpeg]); .gif needs nothing") from err
        iio.imwrite(path, np.stack(frames), fps=fps)
    else:
        raise ValueError(f"--record {path}: use a .gif or .mp4 file name")
    return len(frames)
