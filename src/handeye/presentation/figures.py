"""Figures, drawn with matplotlib (headless Agg backend)."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from handeye.files import write_atomic  # noqa: E402
from handeye.kinematics.table import LookupTable  # noqa: E402


def finger_lengths(table: LookupTable) -> tuple[np.ndarray, np.ndarray]:
    """Imaged finger length [px] and finger midpoint [px] at every known pose."""
    known = table.known
    wrist = table.points[..., 1, :][known].astype(np.float64)
    tip = table.points[..., 2, :][known].astype(np.float64)
    return np.linalg.norm(tip - wrist, axis=1), (tip + wrist) / 2


def distortion_grid(table: LookupTable, width: int, height: int, cells: tuple[int, int] = (16, 12)) -> dict:
    """Mean finger length in each cell of a grid over the image, against the
    mean over all configurations (the data of the paper's Fig. 8)."""
    length, middle = finger_lengths(table)
    average = float(length.mean())
    nx, ny = cells
    col = np.clip((middle[:, 0] / width * nx).astype(int), 0, nx - 1)
    row = np.clip((middle[:, 1] / height * ny).astype(int), 0, ny - 1)
    sums = np.zeros((ny, nx))
    counts = np.zeros((ny, nx))
    np.add.at(sums, (row, col), length)
    np.add.at(counts, (row, col), 1)
    with np.errstate(invalid="ignore"):
        mean = sums / counts
    return {
        "average_px": average,
        "shortest_px": float(length.min()),
        "longest_px": float(length.max()),
        "spread": float((length.max() - length.min()) / length.min()),
        "cell_mean_px": mean,
        "cell_count": counts,
    }


def distortion_figure(table: LookupTable, background: np.ndarray, path: str | Path) -> dict:
    """The paper's Fig. 8: the finger's imaged length over the workspace
    against its average, as icons sized by the difference (scaled by 2):
    red where it looks longer (enlarged), blue where shorter (compressed)."""
    height, width = background.shape[:2]
    grid = distortion_grid(table, width, height)
    mean = grid["cell_mean_px"]
    average = grid["average_px"]
    ny, nx = mean.shape
    fig, ax = plt.subplots(figsize=(8, 6.4), dpi=110)
    ax.imshow(background[:, :, ::-1], extent=(0, width, height, 0))
    cx = (np.arange(nx) + 0.5) * width / nx
    cy = (np.arange(ny) + 0.5) * height / ny
    xx, yy = np.meshgrid(cx, cy)
    ok = np.isfinite(mean)
    diff = np.where(ok, mean - average, 0.0)
    size = (2 * np.abs(diff)) ** 2 * 6  # marker area: icon diameter ~ 2 x the difference
    ax.scatter(xx[ok & (diff > 0)], yy[ok & (diff > 0)], s=size[ok & (diff > 0)], c="#d62728", alpha=0.8, label="longer than average")
    ax.scatter(xx[ok & (diff <= 0)], yy[ok & (diff <= 0)], s=size[ok & (diff <= 0)], c="#1f77b4", alpha=0.8, marker="s", label="shorter than average")
    ax.set_xlim(0, width)
    ax.set_ylim(height, 0)
    ax.set_xlabel("image x [px]")
    ax.set_ylabel("image y [px]")
    ax.set_title(f"Finger length in the image against its average ({average:.1f} px)\n"
                 f"icon size = 2 x difference; range {grid['shortest_px']:.1f} to {grid['longest_px']:.1f} px ({100 * grid['spread']:.0f}% spread)")
    legend = ax.legend(loc="lower right", fontsize=8)
    for handle in legend.legend_handles:
        handle.set_sizes([40])
    fig.tight_layout()
    path = Path(path)
    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix.lstrip(".").lower() or "png")  # written to ``path`` itself, whatever its suffix
    plt.close(fig)
    write_atomic(path, buffer.getvalue())
    return {k: v for k, v in grid.items() if not isinstance(v, np.ndarray)}
