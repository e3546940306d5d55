"""The policies shipped in checkpoints/go2/ load, export consistently and still walk and comply.

Loose thresholds: a few seconds of the walk and compliance experiments catch a broken
checkpoint or a change of env conventions (observation layout, action scale, gains), not
a small loss of performance (docs/results/go2.md has the full-size numbers).
"""

import json
import pathlib

import pytest
from conftest import requires_go2

SHIPPED_DIR = pathlib.Path(__file__).resolve().parents[1] / "checkpoints" / "go2"
MANIFEST = json.loads((SHIPPED_DIR / "manifest.json").read_text())
NAMES = sorted(MANIFEST["policies"])


def test_every_listed_policy_is_shipped_small_and_complete():
    assert NAMES, "checkpoints/go2/manifest.json lists no policy"
    for name in NAMES:
        for suffix in (".pt", ".onnx", ".json"):
            path = SHIPPED_DIR / f"{name}{suffix}"
            assert path.is_file(), f"{path} is listed in the manifest but missing"
            assert path.stat().st_size <= 5 * 2**20, f"{path} is over 5 MB"
        assert (SHIPPED_DIR / f"{name}_curves.png").is_file()


@requires_go2
@pytest.mark.parametrize("name", NAMES)
def test_shipped_policy_walks_complies_and_matches_its_onnx(name, tmp_path):
    from facet_trl.eval import load_policy
    from facet_trl.eval.compliance import ComplianceConfig, run_compliance
    from facet_trl.eval.walk import WalkConfig, run_walk
    from facet_trl.export import onnx_parity
    from facet_trl.play import PlaySession
    from facet_trl.training.checkpoint import load_checkpoint

    ckpt = SHIPPED_DIR / f"{name}.pt"
    stored = load_checkpoint(ckpt)
    assert stored["policy_only"] and stored["stage"] == MANIFEST["policies"][name]["stage"]
    assert onnx_parity(ckpt, SHIPPED_DIR / f"{name}.onnx", num_envs=2, steps=20) <= 1e-5

    policy = load_policy(ckpt)
    session = PlaySession(policy)  # what `facet-trl play --policy checkpoints/go2/NAME.pt` steps
    try:
        for _ in range(10):
            session.step()
    finally:
        session.close()
    walk = run_walk(policy, WalkConfig(velocities=(1.0,), seconds=4.0, since=1.5, forces=False, num_envs=8))
    assert walk["survival_rate"].item() >= 0.75, walk
    assert walk["forward_speed_mps"].item() > 0.2, walk  # moves forward (the student walks slower than commanded: go2.md)
    if policy.task == "facet":
        comply = run_compliance(policy, ComplianceConfig(forces=(10.0,), kds=(8.0,), seconds=4.0, num_envs=8))
        assert comply["survival"].item() >= 0.5, comply
        assert 0.1 < comply["ratio"].item() < 3.0, comply  # yields to the push (a stiff stance gives ~0); go2.md has the full numbers
