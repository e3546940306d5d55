"""Evaluation suite of the paper's experiments on any policy (our checkpoints or the released ONNX policies)."""

from facet_trl.eval.policies import EvalPolicy, load_policy, policy_by_name, rollout

__all__ = ["EvalPolicy", "load_policy", "policy_by_name", "rollout"]
