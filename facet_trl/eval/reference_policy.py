"""Runs the FACET authors' released Go2 ONNX policies (``facet``, ``robust``, ``vanilla``) on our env's observations.

The graphs take one env at a time (batch 1) with their recurrent state ``adapt_hx``;
:class:`ReferencePolicy` loops over envs and carries the states, resetting them where a
new episode starts.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import torch

# index of ("next", "adapt_hx") and "action" among the graph outputs (their README)
_OUTPUTS = {"facet": (5, 11), "robust": (4, 10), "vanilla": (4, 10)}


class ReferencePolicy:
    """One of ``facet``, ``robust``, ``vanilla``; call it with a tensordict holding
    ``policy`` and ``command`` (FACET) or ``command_vel`` (velocity baselines)."""

    NAMES = tuple(_OUTPUTS)

    def __init__(self, folder: pathlib.Path, name: str, num_envs: int):
        import onnxruntime as ort

        self.session = ort.InferenceSession(str(folder / f"{name}_go2.onnx"), providers=["CPUExecutionProvider"])
        meta = json.loads((folder / f"{name}_go2.json").read_text())["onnx"]["meta"]
        self.inputs = [(i.name, k if isinstance(k, str) else k[-1]) for i, k in zip(self.session.get_inputs(), meta["in_keys"])]
        self.hx_index, self.action_index = _OUTPUTS[name]
        self.command_key = "command" if name == "facet" else "command_vel"
        self.hx = np.zeros((num_envs, 128), np.float32)
        self.first = np.ones(num_envs, bool)

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Start new episodes (in the envs of ``mask``, all when None)."""
        mask = np.ones(len(self.hx), bool) if mask is None else np.asarray(mask, bool)
        self.hx[mask] = 0.0
        self.first[mask] = True

    def __call__(self, td) -> torch.Tensor:
        feed = {"policy": td["policy"].cpu().numpy(), "command": td[self.command_key].cpu().numpy(),
                "command_": td[self.command_key].cpu().numpy()}
        actions, hxs = [], []
        for i in range(len(self.hx)):
            args = {}
            for graph_name, key in self.inputs:
                if key == "is_init":
                    args[graph_name] = np.array([bool(self.first[i])])
                elif key == "adapt_hx":
                    args[graph_name] = self.hx[i : i + 1]
                else:
                    args[graph_name] = feed[key][i : i + 1].astype(np.float32)
            out = self.session.run(None, args)
            actions.append(out[self.action_index])
            hxs.append(out[self.hx_index])
        self.first[:] = False
        self.hx = np.concatenate(hxs)
        return torch.from_numpy(np.concatenate(actions))
