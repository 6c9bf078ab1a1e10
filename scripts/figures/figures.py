"""Small helpers shared by the figure scripts (contact sheets under docs/); ``plt`` is pyplot on Agg."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # before pyplot: the figure scripts need no display
import matplotlib.pyplot as plt


def picture(ax, img) -> None:
    """Show an image in an axis without ticks or frame."""
    ax.imshow(img)
    ax.set_xticks([])
    ax.set_yticks([])
    for spine in ax.spines.values():
        spine.set_visible(False)


def save(fig, out: Path, dpi: int, pad: float = 0.4) -> None:
    fig.tight_layout(pad=pad)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    print(f"wrote {out}")
