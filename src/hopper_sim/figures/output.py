"""What every figure module shares: writing a figure to its files, and the case it shows."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402


def save(fig, outputs):
    """Write ``fig`` to each path of ``outputs`` (PNG, PDF) and close it."""
    for path in outputs:
        fig.savefig(path, dpi=160, bbox_inches="tight")
    plt.close(fig)


def case_label(cfg) -> str:
    """The run a picture shows: its law, angle, opening and seed."""
    return (f"{cfg['material']['model']}, {cfg['hopper']['angle']:g}°, "
            f"D = {100 * cfg['hopper']['opening']:g} cm, seed {cfg['seed']}")
