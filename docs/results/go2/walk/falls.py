"""Which force events precede the falls in the walk experiment (go2.md, "Walking"): at a 1.0 m/s command with the
training force distribution (the suite's walk settings, 64 envs, seed 0), for each env that fell, the kinds of
force active in the 1 s before its first fall (0 none, 1 constant, 2 impulse) and the largest horizontal force
vector in that second (an impulse's peak).

    python docs/results/go2/walk/falls.py LABEL=POLICY [LABEL=POLICY ...]   (prints one line per policy)
"""

import collections
import sys

import torch

from facet_trl.eval.policies import load_policy, rollout
from facet_trl.eval.walk import WalkConfig, walk_env_overrides
from facet_trl.transforms import FixedCommand, ImpedanceCommand

cfg = WalkConfig()
for spec in sys.argv[1:]:
    name, path = spec.split("=")
    pol = load_policy(path, name)
    steps = pol.steps(cfg.seconds)
    env = pol.make_env(64, walk_env_overrides(cfg, steps), seed=0)
    env.transform_of(ImpedanceCommand).set_fixed(FixedCommand("velocity", kp=12.0, mass=2.0, velocity=(1.0, 0.0)))
    env.set_seed(0)
    out = rollout(pol, env, steps, name)
    term = out["next", "terminated"].squeeze(-1)
    kind = out["forces", "kind"]  # [N, T]
    vec = out["forces", "vector"]
    counts = collections.Counter()
    mags = []
    window = 50
    for i in range(term.shape[0]):
        ts = term[i].nonzero().flatten()
        if len(ts) == 0:
            continue
        t = int(ts[0])
        k = kind[i, max(0, t - window):t + 1]
        kinds = sorted({int(x) for x in k.tolist()})
        counts[tuple(kinds)] += 1
        mags.append(float(torch.linalg.vector_norm(vec[i, max(0, t - window):t + 1, :2], dim=-1).max()))
    print(name, "falls", sum(counts.values()), "kinds active in the 1 s before the fall:", dict(counts),
          "max |F_xy| before fall (N):", sorted(round(m) for m in mags))
    env.close()
