"""The testbed's revision: part of every trial's identity.

A change to the simulated world that changes what a trial measures bumps it, so results
of different testbeds never mix: a campaign rerun into an old store makes new trials, and
the report refuses to pool revisions (``report.testbed_revision`` picks one).

History:
    1: fixed clutter as one compound body; PyBullet kept only its first 16 obstacles, so
       every fixed layout of more than 16 obstacles ran among 16 (void results).
    2: fixed clutter as compounds of at most 16 obstacles, checked against the
       simulator's shape count when the scene is built; the original campaign's rules
       (stuck rule, goal grid, goal clearance switch) available as options. The spatial
       testbed (``arm=darci``: 3-D worlds, skin, trial loop) first appeared under this
       revision; it has no earlier results to keep apart. On 2026-12-21 its worlds gained
       posts and the ``world.space.name``/``kind`` fields, leaves stopped being placed inside
       each other and were split into bodies of at most 50: every spatial trial's key changed
       with the new fields, so spatial trials run before that never mix with later ones.
"""

from __future__ import annotations

__all__ = ["TESTBED_REVISION"]

#: Revision of the testbed that this code builds (see the history above).
TESTBED_REVISION = 2
