"""World kinds as data: one registry, kind name → kind, that every command asks.

A world kind (:class:`WorldKind`) is one object, in its own package, that says everything
the commands need to know of one family of worlds: the arm schema its arm options fill
(each ``conf/arm/*.yaml`` names its ``kind``), the checks that turn a world into the arm
model, the layout a seed makes, the trial it builds (a :class:`worlds.trial.BuiltTrial`,
which :func:`worlds.trial.run_built` runs for every kind), its picture and animation, its
trial-row fields (``world``, ``n_objects``) and labels, and which of the commands beyond a
campaign and a trial it runs. A new kind is one such object and one line of
:data:`WORLD_KINDS`.

The campaign, the trial app, the cell, feasibility, prediction and the tuner ask this
module (:func:`world_kind`, :func:`require`), never the arm's type. A stored trial's world
names no kind (its identity leaves ``kind`` out, so that trials stored before it was written
keep their keys): :func:`stored_kind` finds it from the arm's fields.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Any, Protocol

from clutterbench.errors import ConfigError
from worlds.params import TaskParams, WorldParams
from worlds.planar.kind import PLANAR
from worlds.record import TrialRecord
from worlds.spatial.kind import SPATIAL, URDF
from worlds.trial import BuiltTrial

__all__ = ["WorldKind", "WORLD_KINDS", "world_kind", "stored_kind", "require"]


class WorldKind(Protocol):
    """One kind of world, as the commands see it."""

    name: str  # its key in WORLD_KINDS, as the arms of this kind name it (``kind``)
    schema: type  # the ``arm`` group's schema its arms fill (campaign.config registers it)
    omits: tuple[str, ...]  # ``world`` fields its trials do not depend on (not in identity)
    runs: tuple[str, ...]  # the commands it runs besides a campaign's and a trial's
    noun: str  # what its obstacles are called ("objects", "bodies")

    def identity(self, world: WorldParams, doc: dict[str, Any]) -> dict[str, Any]:
        """The world's fields ``doc`` (the arm's ``kind`` gone, :attr:`omits` still there)
        as its trials' identity holds them: what the kind adds or resolves."""
        ...

    def validate(self, world: WorldParams) -> Any:
        """Check every value of ``world``; the arm model
        (:class:`controllers.base.ArmModel`). Raises ConfigError naming the key."""
        ...

    def obstacle_count(self, world: WorldParams) -> int:
        """A layout's obstacles: the trials' ``n_objects`` and part of their layout seeds."""
        ...

    def label(self, world: WorldParams) -> str:
        """The trials' ``world`` column."""
        ...

    def cell_label(self, world: WorldParams) -> str:
        """The world in a cell's progress label (``20 obj``, ``78 obj 3-D``)."""
        ...

    def place(self, world: WorldParams) -> str:
        """The world in a trial's one-line description (``20 objects``,
        ``foliage (78 bodies)``)."""
        ...

    def layout(self, world: WorldParams, arm: Any, seed: int, goal_index: int) -> Any:
        """The layout of one trial: obstacles, goal (grid goal ``goal_index``) and start."""
        ...

    def build(self, world: WorldParams, arm: Any, layout: Any) -> BuiltTrial:
        """The trial's world built in the process's client, the arm at its start pose."""
        ...

    def picture(self, path: Path, built: BuiltTrial, rec: TrialRecord, *, world: WorldParams,
                task: TaskParams, arm: Any, layout: Any, title: str, layout_seed: int
                ) -> None:
        """Write the PNG of a trial just run (``rec`` with its log) in ``built``."""
        ...

    def animation(self, world: WorldParams, arm: Any, every: int) -> Any:
        """The probe (:data:`worlds.trial.TickProbe`) that records the animation's frames
        every ``every`` ticks (``.frames``, ``.every``); refused where the kind has none."""
        ...

    def save_animation(self, path: Path, recorder: Any, *, layout: Any, rec: TrialRecord,
                       task: TaskParams, title: str, rate: float | None,
                       fps: float) -> None:
        """Write the animation ``recorder`` recorded (GIF or MP4); ``rate`` None is
        ``trial.rate=auto``, given only to kinds that run "clutter-trial trial.rate=auto"."""
        ...


#: Every world kind, by the ``kind`` its arms name.
WORLD_KINDS: dict[str, WorldKind] = {
    "planar": PLANAR,    # §6: a planar arm among capsules (worlds/planar/kind.py)
    "spatial": SPATIAL,  # §7–§8: a spatial arm in 3-D worlds (worlds/spatial/kind.py)
    "urdf": URDF,  # the same worlds, the arm read from a URDF file (worlds/spatial/urdf_arm.py)
}


def world_kind(world: WorldParams) -> WorldKind:
    """The kind of ``world``: the one its arm names (``world.arm.kind``).

    Raises:
        ConfigError: ``world.arm.kind`` names no kind, or another kind than the schema the
            arm was composed into (its fields are that schema's).
    """
    name = getattr(world.arm, "kind", None)
    kind = WORLD_KINDS.get(name) if isinstance(name, str) else None
    if kind is None:
        raise ConfigError("world.arm.kind", name, "must be one of " + ", ".join(WORLD_KINDS))
    if not isinstance(world.arm, kind.schema):
        raise ConfigError("world.arm.kind", name, f"is not the kind of this arm's schema "
                          f"({type(world.arm).__name__}); leave it as its arm config sets it")
    return kind


def stored_kind(arm: dict[str, Any]) -> WorldKind:
    """The kind of an arm as a trial row stores it (``world_params``' ``arm``, which names
    no kind): the first kind whose schema has every field the row stores (an arm stored
    before a field was added has fewer). An empty description is the default arm's
    (planar, the first kind).

    Raises:
        ConfigError: no kind's schema has those fields.
    """
    keys = set(arm) - {"kind"}
    for kind in WORLD_KINDS.values():
        if keys <= {f.name for f in fields(kind.schema)}:
            return kind
    raise ConfigError("world_params.arm", sorted(keys), "is the arm of no world kind "
                      f"({', '.join(WORLD_KINDS)}): stored by another version of the code?")


def require(world: WorldParams, command: str, *, key: str = "arm", value: Any = None,
            hint: str = "") -> WorldKind:
    """The kind of ``world``, when it runs ``command``; else the refusal, in one line that
    names the command and the kind.

    Args:
        command: e.g. ``clutter-feasibility`` (a kind's :attr:`~WorldKind.runs`).
        key, value: the config key the refusal names (default: ``arm`` and the arm's name).
        hint: what to do instead, appended to the refusal.

    Raises:
        ConfigError: the world's kind does not run ``command``.
    """
    kind = world_kind(world)
    if command in kind.runs:
        return kind
    others = [k.name for k in WORLD_KINDS.values() if command in k.runs]
    where = f"{' and '.join(others)} arms only" if others else "no world kind"
    reason = (f"{command} runs on {where}; this arm's world kind is {kind.name!r}"
              + (f" ({hint})" if hint else ""))
    raise ConfigError(key, getattr(world.arm, "name", kind.name) if value is None else value,
                      reason)
