"""Per-iteration metrics of a run: a CSV (pandas) and PNG plots of the curves.

The CSV is rewritten atomically at each flush, so an interruption never leaves a torn
file; :meth:`RunLog.truncate` drops rows past a checkpoint when a run resumes.
"""

from __future__ import annotations

import os
import pathlib

import pandas as pd

PANELS = (  # one small axis per curve, in reading order; absent columns are skipped
    "episode_return", "episode_length", "falls", "reward", "reward_terms/impedance_pos", "reward_terms/impedance_vel",
    "reward_terms/track_lin_vel_xy", "loss_objective", "loss_critic", "estimator_loss", "latent_reg_loss",
    "action_reg_loss", "teacher_action_loss", "kl_approx", "clip_fraction", "entropy", "explained_variance",
    "action_std", "lr_mean", "lr", "frames_per_s",
)


class RunLog:
    """Rows of scalar metrics, one per iteration, in ``path`` (CSV)."""

    def __init__(self, path: str | os.PathLike):
        self.path = pathlib.Path(path)
        self.rows: list[dict[str, float]] = []
        if self.path.is_file():
            self.rows = pd.read_csv(self.path).to_dict("records")

    def append(self, row: dict[str, float]) -> None:
        self.rows.append(dict(row))

    def truncate(self, iteration: int) -> None:
        """Keep the rows up to and including ``iteration`` (a resumed run rewrites the rest)."""
        self.rows = [r for r in self.rows if r["iteration"] <= iteration]

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame(self.rows)

    def flush(self) -> None:
        tmp = self.path.with_name(f".{self.path.name}.tmp")
        self.frame().to_csv(tmp, index=False)
        os.replace(tmp, self.path)

    def plot(self, path: str | os.PathLike, title: str = "") -> pathlib.Path | None:
        """A PNG of the curves against frames (None until there are two rows)."""
        frame = self.frame()
        if len(frame) < 2:
            return None
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        panels = [c for c in PANELS if c in frame and frame[c].notna().any()]
        cols = 6
        rows = -(-len(panels) // cols)
        fig, axes = plt.subplots(rows, cols, figsize=(2.9 * cols, 2.3 * rows), squeeze=False)
        x = frame["frames"] / 1e6
        for ax, col in zip(axes.flat, panels):
            values = frame[col].dropna()  # a metric some iterations skip (the estimator's, every > 1)
            ax.plot(x[values.index], values, lw=1)
            ax.set_title(col.removeprefix("reward_terms/"), fontsize=9)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
        for ax in axes.flat[len(panels):]:
            ax.axis("off")
        for ax in axes[-1]:
            ax.set_xlabel("frames (M)", fontsize=8)
        fig.suptitle(title)
        fig.tight_layout()
        path = pathlib.Path(path)
        tmp = path.with_name(f".{path.name}.tmp.png")
        fig.savefig(tmp, dpi=90)
        plt.close(fig)
        os.replace(tmp, path)
        return path
