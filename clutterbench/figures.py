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


def save_figure(fig: Any, path: str | Path, dpi: int = 150, *, layout: bool = True,
                atomic: bool = True) -> Path:
    """Write ``fig`` to ``path`` as PNG and close it; returns the path.

    Args:
        fig: a matplotlib figure.
        dpi: its resolution.
        layout: apply ``tight_layout`` first (off for a figure laid out by hand).
        atomic: write under a temporary name and rename when whole
            (:func:`clutterbench.dataset.atomic_path`), so that an interrupted write never
            leaves a truncated PNG. Off where the whole folder is already written aside
            and moved into place when complete (the report's): an error then names the
            file being written, not a temporary one.

    The figure is closed even when the write fails.
    """
    import matplotlib.pyplot as plt

    out = Path(path)
    try:
        if layout:
            fig.tight_layout()
        if atomic:
            with atomic_path(out) as tmp:
                fig.savefig(tmp, dpi=dpi, format="png")
        else:
            out.parent.mkdir(parents=True, exist_ok=True)
            fig.savefig(out, dpi=dpi, format="png")
    finally:
        plt.close(fig)
    return out
