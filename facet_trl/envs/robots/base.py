"""Robot descriptions as data: everything the env needs to know about a robot.

A :class:`RobotCfg` names the model (a Menagerie entry), the joints in the order the
policy sees them, the default pose, PD gains and torque limits, the action scale, and
the bodies that matter to the task (trunk, feet, bodies whose ground contact is
undesired or terminates). The env's code never hard-codes any of these, so a humanoid
or a robot carrying an arm is a new ``RobotCfg``, not a new env.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from facet_trl.config import ConfigError


@dataclass(frozen=True)
class SimSettings:
    """Physical model settings applied in code to the loaded Menagerie model.

    Attributes:
        timestep: physics step (s); ``substeps`` of them make one control step.
        substeps: physics steps per control step (the PD runs inside every one).
        joint_damping / joint_armature / joint_frictionloss: set on every actuated joint.
        foot_friction: sliding friction of the foot geoms (they get contact priority,
            so this is the foot-ground friction; domain randomisation overrides it).
        floor_friction: sliding friction of the ground plane.
        remove_collision_bodies: bodies whose collision geoms are dropped (e.g. Go2 hips).
        self_collision: robot-robot contacts (off: only robot-ground contacts exist).
    """

    timestep: float = 0.005
    substeps: int = 4
    joint_damping: float = 0.1
    joint_armature: float = 0.01
    joint_frictionloss: float = 0.2
    foot_friction: float = 2.0
    floor_friction: float = 2.0
    remove_collision_bodies: tuple[str, ...] = ()
    self_collision: bool = False


@dataclass(frozen=True)
class RobotCfg:
    """One robot, by data.

    Attributes:
        name: registry name (``go2``).
        menagerie_name: folder name in the ``mujoco-menagerie`` registry.
        menagerie_entry: entry point to load (a scene with a floor named ``floor_geom``).
        joint_names: actuated joints in policy order (actions, joint observations).
        default_joint_pos: default pose, same order.
        kp / kd: PD gains per joint; ``tau = kp (q* - q) - kd qdot``.
        torque_limits: per joint (N m); the PD output is clipped to them.
        action_scale: ``q* = q_default + action_scale * a``.
        trunk_body: the floating base (external wrench, base observations).
        foot_geoms: foot collision geoms, in foot order (contact flags, forces, heights).
        foot_names: short names of the feet, same order.
        contact_bodies: bodies whose non-foot collision geoms are watched for ground
            contact (reported as ``undesired_contact``).
        termination_bodies: subset of ``contact_bodies`` whose ground contact for longer
            than the env's ``contact_termination_time`` ends the episode.
        base_height_target: nominal standing height (for rewards).
        init_height: base height at reset.
        floor_geom: name of the ground geom in the scene.
        end_effector_bodies: bodies of an arm's end-effector (empty for pure legged robots).
        sim: physical model settings.
    """

    name: str
    menagerie_name: str
    menagerie_entry: str
    joint_names: tuple[str, ...]
    default_joint_pos: tuple[float, ...]
    kp: tuple[float, ...]
    kd: tuple[float, ...]
    torque_limits: tuple[float, ...]
    action_scale: float
    trunk_body: str
    foot_geoms: tuple[str, ...]
    foot_names: tuple[str, ...]
    contact_bodies: tuple[str, ...]
    termination_bodies: tuple[str, ...]
    base_height_target: float
    init_height: float
    floor_geom: str = "floor"
    end_effector_bodies: tuple[str, ...] = ()
    sim: SimSettings = field(default_factory=SimSettings)

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        for attr in ("default_joint_pos", "kp", "kd", "torque_limits"):
            if len(getattr(self, attr)) != n:
                raise ConfigError(f"robot {self.name}: {attr} has {len(getattr(self, attr))} entries, expected {n}")
        if len(self.foot_geoms) != len(self.foot_names):
            raise ConfigError(f"robot {self.name}: foot_geoms and foot_names differ in length")
        missing = [b for b in self.termination_bodies if b not in self.contact_bodies]
        if missing:
            raise ConfigError(f"robot {self.name}: termination_bodies {missing} are not in contact_bodies")

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    @property
    def num_feet(self) -> int:
        return len(self.foot_geoms)
