"""One colour and one display name per controller, in every figure of every report.

A figure that coloured controllers by their position in its own list gave the same
controller different colours in the end-of-campaign report and in ``clutter-report`` (naive
orange in one, green in the other). Here the colour and the legend name belong to the
controller's name; a controller not listed keeps its code name and a colour of its own,
chosen from the name (the same in every figure and every run).
"""

from __future__ import annotations

import zlib

__all__ = ["STYLES", "ORDER", "SOURCES", "STATISTICS", "SERIES", "color", "display_name"]

#: controller name → (matplotlib colour, display name).
STYLES: dict[str, tuple[str, str]] = {
    "dynamic_mpc": ("C0", "dynamic MPC"),
    "dynamic_mpc_lab": ("midnightblue", "dynamic MPC (lab's code)"),
    "dynamic_mpc_darci": ("C9", "dynamic MPC (§7.2, DARCI)"),
    "dynamic_mpc_tuned": ("C4", "dynamic MPC, tuned"),
    "dynamic_mpc_tuned_original": ("C6", "dynamic MPC, tuned (lab's schedule)"),
    "quasistatic_mpc_paper": ("C1", "quasistatic MPC (lab's loop)"),
    "quasistatic_mpc": ("C2", "quasistatic MPC"),
    "naive": ("C3", "naive"),
}

#: The order controllers are listed in, in every report (``report.controllers``' default):
#: dynamic MPC first, then its variants, then the baselines; others follow, sorted.
ORDER: tuple[str, ...] = ("dynamic_mpc", "dynamic_mpc_lab", "dynamic_mpc_darci",
                          "dynamic_mpc_tuned", "dynamic_mpc_tuned_original",
                          "quasistatic_mpc_paper",
                          "quasistatic_mpc", "naive")

#: Colours left for controllers not in :data:`STYLES`.
_SPARE = ("C5", "C7", "C8", "tab:olive", "tab:cyan", "navy", "maroon", "teal")


def color(controller: str) -> str:
    """The controller's colour in every figure."""
    if controller in STYLES:
        return STYLES[controller][0]
    return _SPARE[zlib.crc32(controller.encode()) % len(_SPARE)]


def display_name(controller: str) -> str:
    """The controller's name in legends: a reader's, not the code's."""
    return STYLES.get(controller, (None, controller))[1]


#: The two readings of one contact force (Figs. 15 and 18): source → (colour, display
#: name). Colours no controller has, so that a reading is never taken for a controller.
SOURCES: dict[str, tuple[str, str]] = {
    "truth": ("black", "ground truth"),
    "skin": ("darkgoldenrod", "skin"),
}

#: Fig. 18's statistics: name → (line style, marker, display name). Told apart by line
#: and marker, so that colour stays the source's.
STATISTICS: dict[str, tuple[str, str, str]] = {
    "max": ("-", "o", "maximum"),
    "p99": ("--", "s", "99th pct"),
    "p50": (":", "^", "50th pct"),
}

#: Line style and marker of the i-th series of one controller (the sweep figures' other
#: settings, e.g. the two directions past a post): a legend tells them apart by both.
SERIES: tuple[tuple[str | tuple[int, tuple[int, ...]], str], ...] = (
    ("-", "o"), ("--", "s"), (":", "^"), ("-.", "D"), ((0, (5, 1, 1, 1)), "v"),
    ((0, (1, 3)), "P"))
