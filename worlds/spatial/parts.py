"""An arm's named parts (``world.arm.parts``): which of its links are the upper arm, the
forearm and the hand, so that a world placed against the arm (the §8 posts,
:mod:`worlds.spatial.posts`) is written once for every arm.

An arm's YAML maps each part's name to a link index or to a list of consecutive link
indices: DARCI's forearm is its link 4, the iiwa's is links 3 and 4 (the elbow to the wrist,
the forearm's twist joint between them). A post names a part where it would name a link,
and its fraction ``along`` is then a fraction of the part's length, measured along the body
axes of its links (:func:`resolve_posts`).

A post naming a part is turned into the link and the fraction of that link before anything
else sees it, the trials' identity included (:meth:`worlds.spatial.kind.SpatialKind.identity`):
so the part names are not in any trial's key, a post written with DARCI's link number and
one naming DARCI's part are one trial, and a stored trial's world holds link numbers only.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from clutterbench.errors import ConfigError

__all__ = ["check_parts", "part_links", "resolve_posts", "names_a_part", "NO_BODY"]

#: A link shorter than this has no body (the joints of a spherical shoulder or wrist) [m].
NO_BODY = 1e-9


def part_links(value: Any) -> list[int]:
    """A part's links as a list, from a YAML's link index or list of them (unchecked)."""
    return [value] if isinstance(value, int) and not isinstance(value, bool) else list(value)


def check_parts(parts: dict[str, Any], lengths: np.ndarray, prefix: str = "world.arm") -> None:
    """Each part of ``parts`` is a link index, or a list of consecutive increasing ones, of
    an arm whose links have body lengths ``lengths`` (m,) [m], and holds a link with a body.

    Raises:
        ConfigError: ``<prefix>.parts.<name>`` naming the first bad part.
    """
    m = len(lengths)
    for name, value in parts.items():
        key = f"{prefix}.parts.{name}"
        if not isinstance(name, str) or not name or name.lstrip("-").isdigit():
            raise ConfigError(f"{prefix}.parts", dict(parts), f"the part name {name!r} is not a "
                              "name (a post names a link by its number, a part by its name)")
        shown = value if isinstance(value, int | str) else list(value)
        try:
            links = part_links(value)
        except TypeError:
            links = []
        ok = bool(links) and all(isinstance(i, int) and not isinstance(i, bool) for i in links)
        if not ok:
            raise ConfigError(key, shown, "needs a link index or a list of link indices "
                              f"(0 to {m - 1})")
        if any(not 0 <= i < m for i in links):
            raise ConfigError(key, shown, f"names a link the arm does not have (its links are "
                              f"0 to {m - 1})")
        if any(b != a + 1 for a, b in zip(links, links[1:], strict=False)):
            raise ConfigError(key, shown, "needs consecutive links in order, from the base "
                              "out (e.g. [3, 4])")
        if all(lengths[i] < NO_BODY for i in links):
            bodies = [i for i in range(m) if lengths[i] >= NO_BODY]
            raise ConfigError(key, shown, f"holds no link with a body (the arm's links with "
                              f"a body: {bodies})")


def names_a_part(post: Any) -> bool:
    """Whether a post's first entry names a part (a string) rather than a link."""
    return isinstance(post[0], str)


def _resolve(i: int, post: list[Any], parts: dict[str, Any], lengths: np.ndarray,
             posts: list[list[Any]], arm_name: str, prefix: str) -> list[Any]:
    """Post ``i`` naming a part, as the link and the fraction of that link it stands at."""
    name, along = post[0], post[1]
    if name not in parts:
        declared = (f"its world.arm.parts: {', '.join(sorted(parts))}" if parts else
                    "it declares none: give its YAML a 'parts' entry, README 'Adding an arm'")
        raise ConfigError(f"{prefix}.posts", posts, f"post {i} names the part {name!r}, which "
                          f"the arm {arm_name!r} does not declare ({declared})")
    if not 0.0 <= along <= 1.0:
        raise ConfigError(f"{prefix}.posts", posts, f"post {i}'s 'along' {along} is not a "
                          f"fraction of the part {name!r} in [0, 1]")
    body = [j for j in part_links(parts[name]) if lengths[j] >= NO_BODY]
    if len(body) == 1:
        # One link: its fraction is the part's, unchanged (DARCI's parts: the same trials as
        # its link numbers, bit for bit).
        return [body[0], along, *post[2:]]
    s = along * float(sum(lengths[j] for j in body))
    start = 0.0
    for j in body:
        if s <= start + lengths[j] or j == body[-1]:
            local = min(max((s - start) / float(lengths[j]), 0.0), 1.0)
            return [j, local, *post[2:]]
        start += float(lengths[j])
    raise AssertionError("unreachable: the last link of the part returns")


def resolve_posts(posts: list[Any], parts: dict[str, Any], lengths: np.ndarray,
                  arm_name: str, prefix: str = "world.space") -> list[list[Any]]:
    """``posts`` with every part named in them turned into a link and its fraction; a post
    that names a link is kept as it is (the same objects: its identity is unchanged).

    Args:
        posts: ``world.space.posts``, each ``[link or part, along, side, gap, ahead]``.
        parts: ``world.arm.parts`` (checked: :func:`check_parts`).
        lengths: the arm's link body lengths, (m,) [m].

    Raises:
        ConfigError: ``<prefix>.posts``: a part the arm does not declare, or an ``along``
            outside [0, 1].
    """
    shown = [list(x) for x in posts]
    return [_resolve(i, list(post), parts, lengths, shown, arm_name, prefix)
            if names_a_part(post) else list(post) for i, post in enumerate(posts)]
