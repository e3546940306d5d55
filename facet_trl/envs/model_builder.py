"""Load a robot from MuJoCo Menagerie and turn it into the model the env steps.

The Menagerie scene is edited in code (``MjSpec``), never copied into the project:

* robot simulation settings (timestep, joint damping/armature/frictionloss, friction,
  removed collision geoms, self-collision) and a contact preset (:mod:`.contact`);
* the motors are replaced by position servos in policy joint order, so MuJoCo itself
  evaluates ``tau = clip(kp (q* - q) - kd qdot)`` in every physics substep and the
  control vector is simply ``q*``;
* sensors for everything the env reports from inside a physics step: per-foot net
  ground force and contact, foot positions, actuator torques, and a contact flag per
  watched collision geom;
* without ``visual`` the mesh geoms (which carry no mass: Menagerie bodies have explicit
  inertials) are dropped, so one copy per world for domain randomisation stays small.

Models come from the ``mujoco-menagerie`` package: set ``MENAGERIE_ROOT`` to a local
Menagerie folder on machines without internet; otherwise the package downloads and
caches the model on first use.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import mujoco
import mujoco_menagerie
import numpy as np

from facet_trl.envs.contact import ContactSettings
from facet_trl.envs.robots.base import RobotCfg


class ModelLoadError(RuntimeError):
    """The robot model could not be found or loaded; the message says how to fix it."""


def load_menagerie_spec(robot: RobotCfg) -> mujoco.MjSpec:
    """The robot's Menagerie entry as an editable spec, with an actionable error when missing."""
    try:
        return mujoco_menagerie.get(robot.menagerie_name).spec(robot.menagerie_entry)
    except Exception as err:  # the package raises several error types (registry, download, parse)
        root = os.environ.get("MENAGERIE_ROOT")
        where = f"MENAGERIE_ROOT={root}" if root else "the mujoco-menagerie download cache (MENAGERIE_ROOT is not set)"
        raise ModelLoadError(
            f"could not load Menagerie model {robot.menagerie_name!r}/{robot.menagerie_entry!r} from {where}: {err}. "
            "Offline machines must set MENAGERIE_ROOT to a folder holding the robot's Menagerie directory."
        ) from err


@dataclass(frozen=True)
class ModelIndex:
    """Addresses into the compiled model that the env's batched code uses."""

    trunk_body: int
    nbody: int
    nu: int
    joint_qpos: np.ndarray  # [J] qpos address per policy joint
    joint_dof: np.ndarray  # [J] dof address per policy joint
    foot_geoms: np.ndarray  # [F]
    foot_contact_sensor: np.ndarray  # [F, 4]: sensordata address of (found, fx, fy, fz)
    foot_pos_sensor: np.ndarray  # [F, 3]
    torque_sensor: np.ndarray  # [J]
    watch_geom_sensor: np.ndarray  # [G] "found" address per watched collision geom
    watch_geom_body: np.ndarray  # [G] index into robot.contact_bodies
    joint_ids: np.ndarray  # [J]
    robot_bodies: np.ndarray  # bodies of the robot (the trunk's subtree)


def _collision_geoms(body: mujoco.MjsBody) -> list[mujoco.MjsGeom]:
    return [g for g in body.geoms if g.contype != 0 or g.conaffinity != 0]


def build_model(robot: RobotCfg, contact: ContactSettings, *, visual: bool = False) -> tuple[mujoco.MjModel, ModelIndex]:
    """Compile the robot's scene with the settings above; returns the model and its index."""
    spec = load_menagerie_spec(robot)
    sim = robot.sim
    spec.option.timestep = sim.timestep
    contact.apply(spec)
    # A diverged world must stay visibly diverged (NaN) so the env can reset it alone.
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)

    try:
        trunk = spec.body(robot.trunk_body)
        floor = spec.geom(robot.floor_geom)
    except Exception as err:
        raise ModelLoadError(f"robot {robot.name}: {err}") from err
    if trunk is None or floor is None:
        raise ModelLoadError(f"robot {robot.name}: trunk body {robot.trunk_body!r} or floor geom {robot.floor_geom!r} not in the model")
    floor.friction = [sim.floor_friction, floor.friction[1], floor.friction[2]]
    robot_bodies = [trunk, *trunk.find_all(mujoco.mjtObj.mjOBJ_BODY)]

    for body in robot_bodies:
        for g in list(body.geoms):
            is_collision = g.contype != 0 or g.conaffinity != 0
            if (not is_collision and not visual) or (is_collision and body.name in sim.remove_collision_bodies):
                spec.delete(g)
            elif is_collision and not sim.self_collision:
                # contype 1 / conaffinity 0: robot geoms touch the floor (conaffinity 1) but not each other.
                g.contype, g.conaffinity = 1, 0
    if not visual:
        for mesh in list(spec.meshes):
            spec.delete(mesh)
        for geom in spec.geoms:
            geom.material = ""
        for asset in list(spec.materials) + list(spec.textures):
            spec.delete(asset)

    for name in robot.foot_geoms:
        g = spec.geom(name)
        if g is None:
            raise ModelLoadError(f"robot {robot.name}: foot geom {name!r} not in the model")
        g.condim = contact.foot_condim
        g.priority = 1  # the foot's friction decides foot-ground contacts
        g.friction = [sim.foot_friction, g.friction[1], g.friction[2]]

    for j_name in robot.joint_names:
        j = spec.joint(j_name)
        if j is None:
            raise ModelLoadError(f"robot {robot.name}: joint {j_name!r} not in the model")
        j.damping = [sim.joint_damping, 0.0, 0.0]  # MuJoCo 4: polynomial damping coefficients
        j.armature = sim.joint_armature
        j.frictionloss = sim.joint_frictionloss

    for act in list(spec.actuators):
        spec.delete(act)
    for i, j_name in enumerate(robot.joint_names):
        act = spec.add_actuator(name=f"pd_{j_name}", target=j_name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=robot.kp[i], kv=robot.kd[i])
        act.ctrllimited = 0
        act.forcelimited = 1
        act.forcerange = [-robot.torque_limits[i], robot.torque_limits[i]]

    for s in list(spec.sensors):
        spec.delete(s)
    # Sensor order is the read order: what the env reads at every substep first (foot contacts,
    # watched geoms), then what it reads at the last substep (foot positions, torques), so the
    # env slices sensordata instead of gathering it.
    for name in robot.foot_geoms:
        spec.add_sensor(
            name=f"contact_{name}",
            type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj.mjOBJ_GEOM,
            objname=robot.floor_geom,
            reftype=mujoco.mjtObj.mjOBJ_GEOM,
            refname=name,
            # data = found | force, reduce = net force (world frame), one slot
            intprm=[3, 3, 1],
        )
    watch: list[tuple[str, int]] = []
    for b_idx, b_name in enumerate(robot.contact_bodies):
        body = spec.body(b_name)
        if body is None:
            raise ModelLoadError(f"robot {robot.name}: contact body {b_name!r} not in the model")
        for k, g in enumerate(_collision_geoms(body)):
            if g.name in robot.foot_geoms:
                continue
            if not g.name:
                g.name = f"{b_name}_collision{k}"
            sname = f"touch_{g.name}"
            spec.add_sensor(
                name=sname,
                type=mujoco.mjtSensor.mjSENS_CONTACT,
                objtype=mujoco.mjtObj.mjOBJ_GEOM,
                objname=g.name,
                reftype=mujoco.mjtObj.mjOBJ_GEOM,
                refname=robot.floor_geom,
                intprm=[1, 0, 1],  # data = found
            )
            watch.append((sname, b_idx))
    for name in robot.foot_geoms:
        spec.add_sensor(name=f"pos_{name}", type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objtype=mujoco.mjtObj.mjOBJ_GEOM, objname=name)
    for j_name in robot.joint_names:
        spec.add_sensor(name=f"tau_{j_name}", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC, objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=f"pd_{j_name}")

    model = spec.compile()
    return model, _index(model, robot, watch)


def _index(model: mujoco.MjModel, robot: RobotCfg, watch: list[tuple[str, int]]) -> ModelIndex:
    def sid(name: str) -> int:
        return model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)]

    joint_ids = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in robot.joint_names])
    trunk = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, robot.trunk_body)
    bodies = [b for b in range(model.nbody) if b == trunk or _is_descendant(model, b, trunk)]
    return ModelIndex(
        trunk_body=trunk,
        nbody=model.nbody,
        nu=model.nu,
        joint_qpos=model.jnt_qposadr[joint_ids].copy(),
        joint_dof=model.jnt_dofadr[joint_ids].copy(),
        foot_geoms=np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in robot.foot_geoms]),
        foot_contact_sensor=np.array([[sid(f"contact_{n}") + k for k in range(4)] for n in robot.foot_geoms]),
        foot_pos_sensor=np.array([[sid(f"pos_{n}") + k for k in range(3)] for n in robot.foot_geoms]),
        torque_sensor=np.array([sid(f"tau_{n}") for n in robot.joint_names]),
        watch_geom_sensor=np.array([sid(s) for s, _ in watch], dtype=np.int64),
        watch_geom_body=np.array([b for _, b in watch], dtype=np.int64),
        joint_ids=joint_ids,
        robot_bodies=np.array(bodies),
    )


def _is_descendant(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    while body > 0:
        if body == ancestor:
            return True
        body = model.body_parentid[body]
    return False
