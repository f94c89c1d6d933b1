"""The 3-D world kinds a spatial arm reaches through: one registry, ``world.space.kind`` →
kind, one line per kind.

A kind (:class:`SpaceKind`) is one object in its own module: its obstacle count (the
trials' ``n_objects`` column and part of their layout seeds), its checks against the arm,
the layout a seed makes and the bodies it builds in the simulator. ``conf/space/*.yaml``
name a kind and set its parameters (:class:`worlds.spatial.params.SpaceParams`); the
§8 multi-contact tests are arrangements of posts (``multicontact_*.yaml``), not a kind.
"""

from __future__ import annotations

from typing import Protocol

from clutterbench.errors import ConfigError
from worlds.params import WorldParams
from worlds.spatial.arm import SpatialArm
from worlds.spatial.foliage import FOLIAGE
from worlds.spatial.layout import Bodies, SpaceLayout
from worlds.spatial.params import SpaceParams
from worlds.spatial.posts import POSTS

__all__ = ["SpaceKind", "SPACES", "space_kind", "make_space_layout"]


class SpaceKind(Protocol):
    """One kind of 3-D world (its parameters: ``world.space.*``)."""

    name: str  # its key in SPACES, as ``world.space.kind`` names it

    def obstacle_count(self, space: SpaceParams) -> int:
        """The obstacles of a layout (the trials' ``n_objects``)."""
        ...

    def check(self, space: SpaceParams, arm: SpatialArm) -> None:
        """What the space must satisfy with this arm (e.g. goals within reach); raises
        ConfigError naming the key. ``space.check()`` has passed."""
        ...

    def layout(self, space: SpaceParams, arm: SpatialArm, seed: int) -> SpaceLayout:
        """The environment of one trial from one seed."""
        ...

    def build(self, cid: int, world: WorldParams, layout: SpaceLayout) -> Bodies:
        """The layout's obstacles in client ``cid`` (the arm and the ground are there)."""
        ...


#: Every 3-D world kind, by ``world.space.kind``.
SPACES: dict[str, SpaceKind] = {
    "foliage": FOLIAGE,  # §7: trunks and spring-held leaves (worlds/spatial/foliage.py)
    "posts": POSTS,      # §8: posts placed against the arm (worlds/spatial/posts.py)
}


def space_kind(space: SpaceParams) -> SpaceKind:
    """The kind of ``space``; ConfigError naming ``world.space.kind`` for an unknown one."""
    kind = SPACES.get(space.kind)
    if kind is None:
        raise ConfigError("world.space.kind", space.kind, "must be one of " + ", ".join(SPACES))
    return kind


def make_space_layout(space: SpaceParams, arm: SpatialArm, seed: int) -> SpaceLayout:
    """The environment of one trial from one seed, of the space's kind."""
    return space_kind(space).layout(space, arm, seed)
