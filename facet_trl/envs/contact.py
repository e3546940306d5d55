"""Contact/solver presets: the speed-versus-fidelity trade-off, by name.

Measured on 2 CPU cores with 1024 Go2 worlds (``benchmarks/env_throughput.py``; figures in
the README). All presets keep the robot settings of :class:`~facet_trl.envs.robots.SimSettings`;
they only change MuJoCo's constraint solver and the feet's contact dimensionality.

* ``menagerie``: Menagerie's own Go2 options (Newton, elliptic cone, impratio 100,
  condim-6 feet). Most faithful friction model, slowest.
* ``pgs``: projected Gauss-Seidel, elliptic cone, impratio 1, condim-3 feet: the browser
  demo's solver with the cone the released policies need (their README).
* ``mjx``: MJX/Playground-style: Newton with one iteration and 5 line-search steps,
  pyramidal cone, condim-3 feet, no implicit Euler damping. Fastest.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import mujoco

from facet_trl.config import ConfigError


@dataclass(frozen=True)
class ContactSettings:
    solver: Literal["newton", "pgs", "cg"]
    cone: Literal["pyramidal", "elliptic"]
    impratio: float
    iterations: int
    ls_iterations: int
    foot_condim: int
    eulerdamp: bool

    def apply(self, spec: mujoco.MjSpec) -> None:
        """Write these settings into ``spec.option`` (feet condim is applied by the builder)."""
        opt = spec.option
        opt.solver = {
            "newton": mujoco.mjtSolver.mjSOL_NEWTON,
            "pgs": mujoco.mjtSolver.mjSOL_PGS,
            "cg": mujoco.mjtSolver.mjSOL_CG,
        }[self.solver]
        opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC if self.cone == "elliptic" else mujoco.mjtCone.mjCONE_PYRAMIDAL
        opt.impratio = self.impratio
        opt.iterations = self.iterations
        opt.ls_iterations = self.ls_iterations
        if self.eulerdamp:
            opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
        else:
            opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)


CONTACT_PRESETS: dict[str, ContactSettings] = {
    "menagerie": ContactSettings("newton", "elliptic", 100.0, 100, 50, 6, True),
    "pgs": ContactSettings("pgs", "elliptic", 1.0, 100, 50, 3, True),
    "mjx": ContactSettings("newton", "pyramidal", 1.0, 1, 5, 3, False),
}


def get_contact_preset(name: str) -> ContactSettings:
    try:
        return CONTACT_PRESETS[name]
    except KeyError:
        raise ConfigError(f"unknown contact preset {name!r} (known: {', '.join(CONTACT_PRESETS)})") from None
