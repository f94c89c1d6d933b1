"""What the report calls things: counts with their noun in the right number ("1 trial",
"2 trials"), and a world by what it holds ("foliage (8 trunks, 70 leaves)", not
"78 objects").

A 3-D world's trials store its ``n_objects`` as the world's own count of bodies (trunks and
leaves together) or as the unused planar default (20 for a post), so a label built from that
column misleads; the world's ``space`` document (the trials' ``world_params``) says what was
there. This module reads that document only: analysis never imports the worlds' code.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pyarrow.compute as pc

from clutterbench import dataset as ds

__all__ = ["plural", "world_label", "world_labels", "direction_label", "PLANAR"]

#: The ``world`` column of a planar trial.
PLANAR = "planar"

#: Nouns whose plural is not the singular with an "s".
_IRREGULAR = {"body": "bodies"}


def plural(n: int, noun: str, many: str | None = None) -> str:
    """``n`` and ``noun`` in its number: ``plural(1, "trial")`` is "1 trial",
    ``plural(12_000, "sample")`` "12,000 samples"."""
    word = noun if n == 1 else (many or _IRREGULAR.get(noun, noun + "s"))
    return f"{n:,} {word}"


def world_label(name: str, space: Mapping[str, Any]) -> str:
    """A 3-D world by what it holds: ``foliage (8 trunks, 70 leaves)``,
    ``post left to right (1 post)``; its name alone when the document says nothing known.

    Args:
        name: the world's name (the trials' ``world`` column).
        space: its ``world_params["space"]`` document.
    """
    parts = []
    if space.get("kind") == "foliage":
        parts = [plural(int(space.get("n_trunks", 0)), "trunk"),
                 plural(int(space.get("n_leaves", 0)), "leaf", "leaves")]
    elif isinstance(space.get("posts"), list):
        parts = [plural(len(space["posts"]), "post")]
    shown = name.replace("_", " ")
    return f"{shown} ({', '.join(parts)})" if parts else shown


def direction_label(world: str) -> str:
    """A Fig. 18 panel's name: ``post_left_to_right`` is "left to right", ``pooled`` is
    "both directions, pooled"."""
    if world == "pooled":
        return "both directions, pooled"
    return world.removeprefix("post_").replace("_", " ")


def world_labels(root: str | Path) -> dict[str, str]:
    """The label of every 3-D world the store's trials ran in (:func:`world_label`), by
    world name; empty for a planar store or one older than the ``world`` column.

    Only the 3-D rows' ``world_params`` are turned into Python objects (a planar campaign
    can hold hundreds of thousands of rows), and one document per world is parsed."""
    found: dict[str, str] = {}
    for f in ds.trial_parts(root):
        if not {"world", "world_params"} <= set(ds.read_part_schema(f).names):
            continue
        t = ds.read_part(f, ["world", "world_params"])
        t = t.filter(pc.not_equal(t["world"], PLANAR))
        for world, params in zip(t["world"].to_pylist(), t["world_params"].to_pylist(),
                                 strict=True):
            if world not in found and params:
                found[world] = world_label(world, json.loads(params).get("space", {}))
    return found
