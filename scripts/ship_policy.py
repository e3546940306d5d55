"""Ship a finished run's policy into checkpoints/go2/: policy checkpoint + ONNX + JSON + curves + manifest entry.

    python scripts/ship_policy.py RUN_DIR NAME --command "facet-trl train ..." [--machine "..."]

The manifest records what produced it (command, frames, iterations, training time summed
from metrics.csv, machine); tests/test_shipped_policies.py checks every entry.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import pathlib
import platform

import torch

from facet_trl.export import export_checkpoint, onnx_parity
from facet_trl.training.checkpoint import load_checkpoint
from facet_trl.training.run_log import RunLog

ROOT = pathlib.Path(__file__).resolve().parents[1]
log = logging.getLogger("ship_policy")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=pathlib.Path)
    parser.add_argument("name")
    parser.add_argument("--command", required=True, help="the command(s) that trained it")
    gpu = torch.cuda.get_device_name(0) if torch.cuda.is_available() else "no GPU"
    parser.add_argument("--machine", default=f"{platform.machine()}, {os.cpu_count()} CPU cores, {gpu}")
    parser.add_argument("--checkpoint", default="final.pt",
                        help="FILE in RUN_DIR/checkpoints, or a path with a / (e.g. a fine-tune of that run's checkpoint)")
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "checkpoints" / "go2")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")

    source = pathlib.Path(args.checkpoint) if "/" in args.checkpoint else args.run_dir / "checkpoints" / args.checkpoint
    files = export_checkpoint(source, args.out, args.name, torchscript=False)
    diff = onnx_parity(files["checkpoint"], files["onnx"])
    if diff > 1e-5:
        raise SystemExit(f"ONNX parity {diff:.2e} > 1e-5: not shipped")
    ckpt = load_checkpoint(files["checkpoint"])
    log_ = RunLog(args.run_dir / "metrics.csv")
    log_.truncate(int(ckpt["iteration"]))  # the curves up to the shipped iteration
    log_.plot(args.out / f"{args.name}_curves.png", title=f"{args.name} ({ckpt['stage']}, {ckpt['frames'] / 1e6:.1f}M frames)")
    metrics = log_.frame()
    manifest_path = args.out / "manifest.json"
    manifest = json.loads(manifest_path.read_text()) if manifest_path.is_file() else {"policies": {}}
    manifest["policies"][args.name] = {
        "stage": ckpt["stage"], "task": ckpt["recipe"]["env"]["task"], "seed": ckpt["recipe"]["seed"],
        "iterations": int(ckpt["iteration"]), "frames": int(ckpt["frames"]),
        "training_hours": round(float((metrics["collect_s"] + metrics["update_s"]).sum()) / 3600, 2),
        "final_episode_return": round(float(metrics["episode_return"].tail(20).mean()), 1),
        "final_episode_length": round(float(metrics["episode_length"].tail(20).mean()), 1),
        "command": args.command, "machine": args.machine, "onnx_parity": diff,
    }
    manifest_path.write_text(json.dumps(manifest, indent=2) + "\n")
    log.info("shipped %s: %s", args.name, ", ".join(str(p) for p in files.values()))


if __name__ == "__main__":
    main()
