"""``ExternalForces``: random (or scripted) pushes on the robot's trunk.

Four kinds (the first three from the paper appendix "External forces"), at most one active per env:

* ``constant``: per-axis uniform in ±(40, 40, 15) N, held 1–4 s;
* ``impulse``: a triangular ramp 0 → peak → 0 over 0.4–0.6 s, peak 80–200 N in x and y
  (random signs) and 0–20 N in z; each step applies the ramp's exact mean over the step,
  so the applied impulse is exactly ``peak · duration / 2``;
* ``spring``: a stiff tether to an anchor behind the robot, ``kp (anchor − x) − kd v``,
  clipped to 100 N;
* ``wall``: the soft-collision experiment's spring-damper wall as an event (off in the
  paper's distribution): a plane 0.1–1 m ahead of the robot, normal to its heading at the
  start, pushing back with ``-(K d + D ḋ) n`` while the base penetrates it by ``d > 0``
  (:func:`~facet_trl.transforms.virtual_wall.wall_force`), for 2–4 s.

Every force acts at a random offset from the trunk's centre of mass (drawn in the base
frame, ±0.1 m per axis), so it also produces a torque. A new force starts in an env with
no active force with the per-step probability of its kind, scaled by an optional linear
curriculum over the first ``curriculum_steps`` env steps.

Writes ``ext_force`` / ``ext_force_offset`` (world frame) into the action-side
tensordict before each env step (consumed by ``LeggedEnv``); the env reports the wrench
it applied as ``applied_ext_force`` / ``applied_ext_torque``, the true force the
reference model and privileged observations use. Per-env state under ``prefix``:
``kind`` [N], ``elapsed``, ``duration``, ``time`` [N], ``vector``, ``offset_b``,
``anchor`` [N, 3], ``gains`` [N, 2] (a wall keeps its origin in ``anchor``, its unit normal in
``vector`` and its stiffness and damping in ``gains``).

:meth:`ExternalForces.set_script` replaces sampling by a :class:`ScriptedForce` that
starts at a given episode time in every env (evaluation).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs.transforms import Transform

from facet_trl.config import ConfigError, check_range
from facet_trl.math import quat_rotate, yaw_from_quat
from facet_trl.transforms._state import expand_mask, reset_ids, reset_rows, scatter_state
from facet_trl.transforms.force_profiles import spring_pull, triangle_step_average
from facet_trl.transforms.virtual_wall import wall_force

NONE, CONSTANT, IMPULSE, SPRING, WALL = 0, 1, 2, 3, 4
KINDS = {"constant": CONSTANT, "impulse": IMPULSE, "spring": SPRING, "wall": WALL}


@dataclass
class ExternalForcesConfig:
    """Random external forces (paper defaults; per-step start probabilities from the authors' Go2 code).

    Attributes:
        constant_prob / impulse_prob / spring_prob / wall_prob: per-step start probability when no force is active.
        constant_scale: max |F| per axis of constant forces (N).
        constant_duration / impulse_duration / spring_duration / wall_duration: (s).
        impulse_peak_xy / impulse_peak_z: peak magnitude ranges (N), random signs.
        spring_kp / spring_kd: tether gains; spring_max_force: its clip (N);
        spring_anchor_distance: the anchor sits this far behind the robot (m).
        wall_distance: range of the wall's distance ahead of the robot (m);
        wall_stiffness / wall_damping: its spring (N/m) and damper (N·s/m), the suite's wall by default.
        wall_min_speed: a wall starts only where the robot moves at least this fast along its heading (m/s; 0:
            anywhere); elsewhere a wall drawn that step starts nothing, so walls are met at speed.
        offset_scale: max application-point offset per base axis (m).
        curriculum_steps: linear ramp of the start probabilities over this many env steps (0: off).
    """

    constant_prob: float = 0.01
    constant_scale: tuple[float, float, float] = (40.0, 40.0, 15.0)
    constant_duration: tuple[float, float] = (1.0, 4.0)
    impulse_prob: float = 0.005
    impulse_peak_xy: tuple[float, float] = (80.0, 200.0)
    impulse_peak_z: tuple[float, float] = (0.0, 20.0)
    impulse_duration: tuple[float, float] = (0.4, 0.6)
    spring_prob: float = 0.0
    spring_kp: tuple[float, float] = (60.0, 80.0)
    spring_kd: tuple[float, float] = (10.0, 20.0)
    spring_duration: tuple[float, float] = (2.0, 4.0)
    spring_max_force: float = 100.0
    spring_anchor_distance: float = 0.2
    wall_prob: float = 0.0
    wall_distance: tuple[float, float] = (0.1, 1.0)
    wall_stiffness: float = 700.0
    wall_damping: float = 4.0
    wall_duration: tuple[float, float] = (2.0, 4.0)
    wall_min_speed: float = 0.0
    offset_scale: tuple[float, float, float] = (0.1, 0.1, 0.1)
    curriculum_steps: int = 0

    def __post_init__(self) -> None:
        probs = (self.constant_prob, self.impulse_prob, self.spring_prob, self.wall_prob)
        if any(p < 0 for p in probs) or sum(probs) > 1:
            raise ConfigError(f"forces: start probabilities must be >= 0 and sum to <= 1, got {probs}")
        for name in ("constant_duration", "impulse_duration", "spring_duration", "wall_duration"):
            check_range(f"forces.{name}", getattr(self, name), 1e-3)
        for name in ("impulse_peak_xy", "impulse_peak_z", "spring_kp", "spring_kd", "wall_distance"):
            check_range(f"forces.{name}", getattr(self, name), 0.0)
        if self.wall_stiffness < 0 or self.wall_damping < 0:
            raise ConfigError(f"forces.wall_stiffness and wall_damping must be >= 0, got "
                              f"{self.wall_stiffness}, {self.wall_damping}")
        if self.wall_min_speed < 0:
            raise ConfigError(f"forces.wall_min_speed must be >= 0, got {self.wall_min_speed}")
        if self.curriculum_steps < 0:
            raise ConfigError(f"forces.curriculum_steps must be >= 0, got {self.curriculum_steps}")


@dataclass(frozen=True)
class ScriptedForce:
    """One force applied in every env at episode time ``start``.

    ``vector`` is the constant force or the impulse peak in the robot's heading frame at
    the start (forward, left, up); ``offset`` is the application point in the base frame.
    """

    kind: Literal["constant", "impulse"] = "impulse"
    start: float = 2.0
    duration: float = 0.5
    vector: tuple[float, float, float] = (0.0, 200.0, 0.0)
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if self.kind not in ("constant", "impulse"):
            raise ConfigError(f"scripted force kind must be 'constant' or 'impulse', got {self.kind!r}")
        if self.duration <= 0 or self.start < 0:
            raise ConfigError("scripted force needs duration > 0 and start >= 0")


class ExternalForces(Transform):
    """Random or scripted external forces on the trunk (see module docstring).

    Args:
        cfg: sampling configuration.
        dt: control period (s).
        prefix: key prefix of the per-env state.
        seed: seed of the transform's generator.
    """

    state_names = ("kind", "elapsed", "duration", "time", "vector", "offset_b", "anchor", "gains")

    def __init__(self, cfg: ExternalForcesConfig | None = None, dt: float = 0.02, prefix: str = "forces", seed: int = 0):
        self.cfg = cfg or ExternalForcesConfig()
        self.dt = dt
        self.prefix = prefix
        self.script: ScriptedForce | None = None
        self.env_steps = 0  # for the curriculum (global progress, checkpointed by the trainer)
        super().__init__(
            in_keys=["base_pos_w", "base_quat_w", "base_lin_vel_w"],
            out_keys=[(prefix, k) for k in self.state_names],
            in_keys_inv=[],
            out_keys_inv=["ext_force", "ext_force_offset"],
        )
        self.generator = torch.Generator().manual_seed(seed)

    def key(self, name: str) -> tuple[str, str]:
        return (self.prefix, name)

    def seed(self, seed: int) -> None:
        self.generator.manual_seed(seed)

    def set_script(self, script: ScriptedForce | None) -> None:
        """Apply ``script`` in every env from now on (None: back to random forces)."""
        self.script = script

    # ------------------------------------------------------------------ the force of a step
    def _force(self, td: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        kind = td.get(self.key("kind")).unsqueeze(-1)
        vector = td.get(self.key("vector"))
        force = torch.where(kind == CONSTANT, vector, 0.0)
        if bool((kind == IMPULSE).any()):
            ramp = triangle_step_average(td.get(self.key("elapsed")), self.dt, td.get(self.key("duration"))).unsqueeze(-1)
            force = torch.where(kind == IMPULSE, ramp * vector, force)
        if bool((kind == SPRING).any()):
            gains = td.get(self.key("gains"))
            tether = spring_pull(
                td.get(self.key("anchor")), td.get("base_pos_w"), td.get("base_lin_vel_w"),
                gains[..., :1], gains[..., 1:], self.cfg.spring_max_force,
            )
            force = torch.where(kind == SPRING, tether, force)
        if bool((kind == WALL).any()):
            gains = td.get(self.key("gains"))
            wall = wall_force(td.get("base_pos_w"), td.get("base_lin_vel_w"), td.get(self.key("anchor"))[..., :2],
                              vector[..., :2], gains[..., :1], gains[..., 1:])
            force = torch.where(kind == WALL, wall, force)
        offset = torch.where(kind == NONE, 0.0, quat_rotate(td.get("base_quat_w"), td.get(self.key("offset_b"))))
        return force, offset

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        force, offset = self._force(tensordict)
        tensordict.set("ext_force", force)
        tensordict.set("ext_force_offset", offset)
        return tensordict

    # ------------------------------------------------------------------ sampling
    def _uniform(self, lo, hi, shape) -> torch.Tensor:
        lo, hi = torch.as_tensor(lo, dtype=torch.float32), torch.as_tensor(hi, dtype=torch.float32)
        return lo + (hi - lo) * torch.rand(shape, generator=self.generator)

    def _signed(self, lo, hi, shape) -> torch.Tensor:
        sign = torch.where(torch.rand(shape, generator=self.generator) < 0.5, -1.0, 1.0)
        return sign * self._uniform(lo, hi, shape)

    def _kinds(self, n: int) -> torch.Tensor:
        """Which force (if any) would start in each of ``n`` envs this step."""
        cfg = self.cfg
        scale = 1.0 if cfg.curriculum_steps == 0 else min(1.0, self.env_steps / cfg.curriculum_steps)
        edges = (torch.tensor([cfg.constant_prob, cfg.impulse_prob, cfg.spring_prob, cfg.wall_prob]) * scale).cumsum(0)
        u = torch.rand(n, generator=self.generator)
        # kinds 1..WALL below each edge; WALL + 1, above the last, wraps to NONE
        return (torch.bucketize(u, edges, right=True) + 1) % (WALL + 1)

    @staticmethod
    def _forward_speed(td: TensorDictBase) -> torch.Tensor:
        """[n] the base's velocity along its heading (m/s)."""
        yaw = yaw_from_quat(td.get("base_quat_w"))
        velocity = td.get("base_lin_vel_w")
        return velocity[..., 0] * torch.cos(yaw) + velocity[..., 1] * torch.sin(yaw)

    def _draw(self, kind: torch.Tensor, base_pos: torch.Tensor, base_quat: torch.Tensor) -> dict[str, torch.Tensor]:
        """The parameters of new forces of the given ``kind`` [n], for robots at ``base_pos``/``base_quat`` [n, ...].

        Sampling runs on the CPU generator; the result moves to ``base_pos``'s device.
        """
        device = base_pos.device
        kind, base_pos, base_quat = kind.cpu(), base_pos.cpu(), base_quat.cpu()
        cfg, n = self.cfg, len(kind)
        constant = self._uniform([-s for s in cfg.constant_scale], cfg.constant_scale, (n, 3))
        peak = torch.cat([self._signed(*cfg.impulse_peak_xy, (n, 2)), self._signed(*cfg.impulse_peak_z, (n, 1))], -1)
        duration = torch.stack([
            self._uniform(*cfg.constant_duration, (n,)), self._uniform(*cfg.impulse_duration, (n,)),
            self._uniform(*cfg.spring_duration, (n,)),
        ], -1).gather(-1, (kind.clamp(1, 3) - 1).unsqueeze(-1)).squeeze(-1)
        yaw = yaw_from_quat(base_quat)
        heading = torch.stack([torch.cos(yaw), torch.sin(yaw), torch.zeros_like(yaw)], -1)
        offset_b = self._uniform([-s for s in cfg.offset_scale], cfg.offset_scale, (n, 3))
        spring_gains = torch.stack([self._uniform(*cfg.spring_kp, (n,)), self._uniform(*cfg.spring_kd, (n,))], -1)
        wall = (kind == WALL).unsqueeze(-1)
        ahead = torch.full((n, 1), -cfg.spring_anchor_distance)
        if bool(wall.any()):  # drawn last and only for walls, so runs without them keep their random stream
            duration = torch.where(wall.squeeze(-1), self._uniform(*cfg.wall_duration, (n,)), duration)
            ahead = torch.where(wall, self._uniform(*cfg.wall_distance, (n, 1)), ahead)
        fresh = {
            "kind": kind.to(torch.int64),
            "elapsed": torch.zeros(n),
            "duration": duration,
            "vector": torch.where((kind == CONSTANT).unsqueeze(-1), constant, torch.where(wall, heading, peak)),
            "offset_b": offset_b,
            "anchor": base_pos + heading * ahead,
            "gains": torch.where(wall, torch.tensor([cfg.wall_stiffness, cfg.wall_damping]), spring_gains),
        }
        return {k: v.to(device) for k, v in fresh.items()}

    def _scripted(self, td: TensorDictBase, n: int) -> dict[str, torch.Tensor]:
        s, device = self.script, td.device
        yaw = yaw_from_quat(td.get("base_quat_w"))
        c, si = torch.cos(yaw), torch.sin(yaw)
        fx, fy, fz = s.vector
        vector = torch.stack([fx * c - fy * si, fx * si + fy * c, torch.full_like(yaw, fz)], -1)
        return {
            "kind": torch.full((n,), KINDS[s.kind], dtype=torch.int64, device=device),
            "elapsed": torch.zeros(n, device=device),
            "duration": torch.full((n,), s.duration, device=device),
            "vector": vector,
            "offset_b": torch.tensor(s.offset, dtype=torch.float32, device=device).expand(n, 3).clone(),
            "anchor": td.get("base_pos_w").clone(),
            "gains": torch.zeros(n, 2, device=device),
        }

    # ------------------------------------------------------------------ hooks
    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        n = next_tensordict.batch_size[0] if next_tensordict.batch_dims else 1
        state = {name: tensordict.get(self.key(name)) for name in self.state_names}
        state["elapsed"] = state["elapsed"] + self.dt
        state["time"] = state["time"] + self.dt
        state["kind"] = torch.where(state["elapsed"] >= state["duration"] - 1e-6, NONE, state["kind"])
        if self.script is not None:
            start = (state["time"] - self.script.start).abs() < 0.5 * self.dt
            fresh = self._scripted(next_tensordict, n)
            for name, value in fresh.items():
                state[name] = torch.where(expand_mask(start, value), value, state[name])
        else:
            self.env_steps += n
            kind = self._kinds(n).to(next_tensordict.device)
            if self.cfg.wall_min_speed > 0:
                kind = torch.where((kind == WALL) & (self._forward_speed(next_tensordict) < self.cfg.wall_min_speed),
                                   NONE, kind)
            ids = ((state["kind"] == NONE) & (kind != NONE)).nonzero().squeeze(-1)
            if len(ids):
                fresh = self._draw(kind[ids], next_tensordict.get("base_pos_w")[ids], next_tensordict.get("base_quat_w")[ids])
                for name, value in fresh.items():
                    state[name] = state[name].clone()
                    state[name][ids] = value
        for name, value in state.items():
            next_tensordict.set(self.key(name), value)
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        ids = reset_ids(tensordict, tensordict_reset.batch_size, tensordict_reset.device)
        n = len(ids)
        if self.script is not None and self.script.start < 0.5 * self.dt:  # a script that starts with the episode
            fresh = self._scripted(reset_rows(tensordict_reset, ("base_pos_w", "base_quat_w"), ids), n)
        else:  # no force: the other fields are rewritten when one starts
            device = tensordict_reset.device
            fresh = {
                "kind": torch.full((n,), NONE, dtype=torch.int64, device=device),
                "elapsed": torch.zeros(n, device=device),
                "duration": torch.ones(n, device=device),
                "vector": torch.zeros(n, 3, device=device),
                "offset_b": torch.zeros(n, 3, device=device),
                "anchor": tensordict_reset.get("base_pos_w")[ids],
                "gains": torch.zeros(n, 2, device=device),
            }
        fresh["time"] = torch.zeros(n, device=tensordict_reset.device)
        for name, value in fresh.items():
            scatter_state(tensordict, tensordict_reset, self.key(name), ids, value)
        return tensordict_reset

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        batch, device = observation_spec.shape, observation_spec.device
        shapes = {"elapsed": (), "duration": (), "time": (), "vector": (3,), "offset_b": (3,), "anchor": (3,), "gains": (2,)}
        observation_spec[self.key("kind")] = Unbounded(shape=batch, dtype=torch.int64, device=device)
        for name, shape in shapes.items():
            observation_spec[self.key(name)] = Unbounded(shape=(*batch, *shape), dtype=torch.float32, device=device)
        return observation_spec
