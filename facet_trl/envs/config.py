"""Configuration of the batched legged env (dataclasses; build from YAML with ``from_dict``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from facet_trl.config import ConfigError, check_range
from facet_trl.envs.contact import get_contact_preset
from facet_trl.envs.robots import get_robot

Range = tuple[float, float]


@dataclass
class DomainRandConfig:
    """Per-env domain randomisation, redrawn at every reset of that env.

    ``enabled`` is the master switch; any single term is switched off by setting it to
    ``None`` (``null`` in YAML). Defaults are the FACET authors' Go2 ranges
    (reference facts §6). Model-level terms (friction, restitution, mass, gains,
    armature) give every env its own copy of the (small, mesh-free) MuJoCo model.

    Attributes:
        foot_friction: sliding friction of the feet.
        foot_restitution: coefficient of restitution of foot impacts, realised through
            the contact damping ratio ``zeta = -ln e / sqrt(pi^2 + ln^2 e)`` (e = 0: MuJoCo's
            default critically damped contact). **Off by default**, unlike the authors'
            U(0, 0.5): PhysX, where they trained, applies restitution only above its bounce
            threshold (2 m/s), which walking foot impacts do not reach, while MuJoCo's
            damping acts on every contact; with it on, the released FACET policy walks at
            0.34 m/s instead of 0.97 m/s at a 1.5 m/s command (16 envs, every other term off).
        body_mass_scale: independent factor per robot body on mass and inertia.
        kp_scale / kd_scale: factors on the PD gains (all joints of an env together).
        armature: joint armature (kg m^2), all joints of an env together.
        joint_offset: calibration offset (rad) per joint, added to the PD target.
        action_delay: integer number of physics substeps (inclusive range) the new
            action waits before reaching the PD.
        action_alpha: low-pass coefficient ``a_f <- a_f + alpha (a - a_f)``.
        init_joint_pos_scale: factor on the default pose at reset.
    """

    enabled: bool = False
    foot_friction: Range | None = (0.5, 4.0)
    foot_restitution: Range | None = None  # see the docstring: the authors' (0.0, 0.5) has no PhysX-like effect here
    body_mass_scale: Range | None = (0.8, 1.2)
    kp_scale: Range | None = (0.8, 1.2)
    kd_scale: Range | None = (0.8, 1.2)
    armature: Range | None = (0.0, 0.02)
    joint_offset: Range | None = (-0.05, 0.05)
    action_delay: tuple[int, int] | None = (0, 1)
    action_alpha: Range | None = (0.5, 1.0)
    init_joint_pos_scale: Range | None = (0.8, 1.2)

    def __post_init__(self) -> None:
        limits = {
            "foot_friction": (0.0, 10.0),
            "foot_restitution": (0.0, 0.99),
            "body_mass_scale": (0.01, 100.0),
            "kp_scale": (0.0, 100.0),
            "kd_scale": (0.0, 100.0),
            "armature": (0.0, 10.0),
            "joint_offset": (-1.0, 1.0),
            "action_delay": (0, 100),
            "action_alpha": (1e-3, 1.0),
            "init_joint_pos_scale": (0.0, 10.0),
        }
        for name, (lo, hi) in limits.items():
            value = getattr(self, name)
            if value is not None:
                check_range(f"randomization.{name}", value, lo, hi)

    def active(self, name: str) -> bool:
        return self.enabled and getattr(self, name) is not None

    @property
    def per_env_models(self) -> bool:
        return any(self.active(n) for n in ("foot_friction", "foot_restitution", "body_mass_scale", "kp_scale", "kd_scale", "armature"))


@dataclass
class LeggedEnvConfig:
    """The batched legged env.

    Attributes:
        robot: registry name (``go2``).
        num_envs: number of independent MuJoCo worlds.
        num_threads: threads of the persistent MuJoCo rollout pool (0: the calling thread).
        contact: contact/solver preset (:data:`facet_trl.envs.contact.CONTACT_PRESETS`).
        max_episode_steps: truncation after this many control steps.
        random_initial_episode_length: each world's first episode starts at a uniformly random step in
            ``[0, max_episode_steps)`` (rsl_rl's ``init_at_random_ep_len``), so that the worlds reset at once
            time out at spread steps instead of together; later episodes start at 0. For training envs: the
            evaluation suite and the end-of-run check turn it off.
        contact_termination_time: ground contact of a termination body for longer than this (s) ends the episode.
        tilt_termination: ``|g_xy|`` of the projected gravity at or above this ends the episode.
        action_filter: where the action low-pass runs: every physics ``substep`` (the
            authors' training) or once per control ``step`` (the released policies' demo).
        action_alpha: low-pass coefficient when its randomisation is off (1: no filter).
        max_joint_speed: a world whose |qvel| exceeds this is treated as diverged.
        device: torch device of the outputs (physics always runs on the CPU).
        randomization: domain randomisation.
    """

    robot: str = "go2"
    num_envs: int = 16
    num_threads: int = 2
    contact: str = "pgs"
    max_episode_steps: int = 1000
    random_initial_episode_length: bool = False
    contact_termination_time: float = 0.04
    tilt_termination: float = 0.9
    action_filter: Literal["substep", "step"] = "substep"
    action_alpha: float = 1.0
    max_joint_speed: float = 1000.0
    device: str = "cpu"
    randomization: DomainRandConfig = field(default_factory=DomainRandConfig)

    def __post_init__(self) -> None:
        get_robot(self.robot)
        get_contact_preset(self.contact)
        if self.num_envs < 1:
            raise ConfigError(f"num_envs must be >= 1, got {self.num_envs}")
        if self.num_threads < 0:
            raise ConfigError(f"num_threads must be >= 0, got {self.num_threads}")
        if self.max_episode_steps < 1:
            raise ConfigError(f"max_episode_steps must be >= 1, got {self.max_episode_steps}")
        if not 0.0 < self.action_alpha <= 1.0:
            raise ConfigError(f"action_alpha must be in (0, 1], got {self.action_alpha}")
        if not 0.0 < self.tilt_termination <= 1.0:
            raise ConfigError(f"tilt_termination must be in (0, 1], got {self.tilt_termination}")
        if self.contact_termination_time < 0:
            raise ConfigError(f"contact_termination_time must be >= 0, got {self.contact_termination_time}")
