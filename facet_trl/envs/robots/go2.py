"""Unitree Go2 (MuJoCo Menagerie ``unitree_go2``), set up as the FACET authors trained it.

Joint order is Isaac Lab's (all hips, all thighs, all calves), which the released
policies use. Gains, limits and scale follow the paper's authors (reference facts §4.3):
PD 25 / 0.5 on every joint, torque limits 23.5 / 23.5 / 35.5 N m, ``q* = q0 + 0.5 a``,
50 Hz control over 4 physics steps of 5 ms.

Model settings differ from Menagerie's on purpose (the released policies were trained in
Isaac Lab and walk in MuJoCo only with these, see ``shared/reference_policies/README.md``):
joint damping 0.1 instead of 2 (2 cripples every policy), foot and floor friction 2.0,
the four hip collision cylinders removed, and no self-collision (as Isaac Lab's Go2).
"""

from facet_trl.envs.robots.base import RobotCfg, SimSettings

_LEGS = ("FL", "FR", "RL", "RR")

GO2 = RobotCfg(
    name="go2",
    menagerie_name="unitree_go2",
    menagerie_entry="scene",
    joint_names=tuple(f"{leg}_{part}_joint" for part in ("hip", "thigh", "calf") for leg in _LEGS),
    default_joint_pos=(0.1, -0.1, 0.1, -0.1, 0.7, 0.7, 0.8, 0.8, -1.5, -1.5, -1.5, -1.5),
    kp=(25.0,) * 12,
    kd=(0.5,) * 12,
    torque_limits=(23.5,) * 8 + (35.5,) * 4,
    action_scale=0.5,
    trunk_body="base",
    foot_geoms=_LEGS,
    foot_names=_LEGS,
    contact_bodies=("base", *(f"{leg}_thigh" for leg in _LEGS), *(f"{leg}_calf" for leg in _LEGS)),
    termination_bodies=("base", *(f"{leg}_thigh" for leg in _LEGS), *(f"{leg}_calf" for leg in _LEGS)),
    base_height_target=0.35,
    init_height=0.4,
    sim=SimSettings(remove_collision_bodies=tuple(f"{leg}_hip" for leg in _LEGS)),
)
