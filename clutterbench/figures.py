"""The one way every picture of the project is saved (report figures, trial pictures and
plots, the tuner's plots): laid out, written atomically as PNG, and closed.

matplotlib is imported by the callers (each selects the Agg backend first); this module
only needs the figure they made.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from clutterbench.dataset import atomic_path

__all__ = ["save_figure"]


def save_figure(fig: Any, path: str | Path, dpi: int = 150, *, layout: bool = True) -> Path:
    """Write ``fig`` to ``path`` as PNG and close it; returns the path.

    Args:
        fig: a matplotlib figure.
        dpi: its resolution.
        layout: apply ``tight_layout`` first (off for a figure laid out by hand).

    The file is written under a temporary name and renamed when whole
    (:func:`clutterbench.dataset.atomic_path`), so an interrupted report never leaves a
    truncated PNG; the figure is closed even when the write fails.
    """
    import matplotlib.pyplot as plt

    out = Path(path)
    try:
        if layout:
            fig.tight_layout()
        with atomic_path(out) as tmp:
            fig.savefig(tmp, dpi=dpi, format="png")
    finally:
        plt.close(fig)
    return out
