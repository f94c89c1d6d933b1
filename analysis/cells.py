"""Settings and cells: a setting is one combination of the setting columns (e.g. 20 objects,
5 N), a cell is a setting and a controller. Every table row and figure panel is one of them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .labels import plural
from .schema import ERROR_OUTCOME

__all__ = ["Cells", "build_cells", "format_setting_value"]

#: The paper's two axes: always in a setting's label, even when constant.
_ALWAYS_LABELLED = ("n_objects", "f_threshold")


def format_setting_value(column: str, value: object) -> str:
    """A setting value as the paper writes it: ``20 objects``, ``1 object``, ``5 N``,
    ``fixed``."""
    if column == "n_objects":
        return plural(int(value), "object")  # type: ignore[call-overload]
    if column == "f_threshold":
        return f"{float(value):g} N"  # type: ignore[arg-type]
    if column == "movable":
        return "movable" if bool(value) else "fixed"
    if column in ("campaign", "world"):
        return str(value)
    return f"{column}={value}"


@dataclass(frozen=True)
class Cells:
    """The settings and cells of a dataset.

    Attributes:
        setting_columns: the trial columns that define a setting.
        settings: one row per setting (row = setting id): the setting columns and ``label``.
        controllers: controller names in report order.
        cells: one row per cell present in the data (row = cell id): ``setting``
            (setting id), ``controller``, ``label``.
        trial_setting: setting id of each trial row, shape (n_trials,) int64.
        trial_cell: cell id of each trial row, shape (n_trials,) int64.
        valid: whether each trial counts (``outcome != "error"``), shape (n_trials,) bool.
        constant: setting columns with one value in the whole dataset, and that value.
    """

    setting_columns: tuple[str, ...]
    settings: pd.DataFrame
    controllers: tuple[str, ...]
    cells: pd.DataFrame
    trial_setting: np.ndarray
    trial_cell: np.ndarray
    valid: np.ndarray
    constant: dict[str, object]

    @property
    def n_cells(self) -> int:
        return len(self.cells)

    def controllers_in(self, setting: int) -> list[str]:
        """Controllers with at least one trial in a setting, in report order."""
        sel = self.cells["setting"].to_numpy() == setting
        present = set(self.cells.loc[sel, "controller"])
        return [c for c in self.controllers if c in present]

    def cell_id(self, setting: int, controller: str) -> int | None:
        sel = (self.cells["setting"] == setting) & (self.cells["controller"] == controller)
        ids = np.flatnonzero(sel.to_numpy())
        return int(ids[0]) if ids.size else None


def _label(row: pd.Series, labelled: Sequence[str], worlds: Mapping[str, str]) -> str:
    """A setting's label from its ``labelled`` columns; a 3-D world's label stands for its
    name and its object count."""
    world = worlds.get(str(row["world"])) if "world" in row.index else None
    parts = []
    for c in labelled:
        if world is not None and c in ("world", "n_objects"):
            if world not in parts:
                parts.append(world)
        else:
            parts.append(format_setting_value(c, row[c]))
    return ", ".join(parts)


def _controller_order(names: Sequence[str], preferred: Sequence[str] | None) -> tuple[str, ...]:
    present = sorted(set(names))
    first = [c for c in (preferred or ()) if c in present]
    return tuple(first + [c for c in present if c not in first])


def build_cells(
    trials: pd.DataFrame,
    setting_columns: Sequence[str],
    controller_order: Sequence[str] | None = None,
    world_labels: Mapping[str, str] | None = None,
) -> Cells:
    """Group trials into settings and cells (vectorised: pandas group codes, no row loop).

    Args:
        trials: the trials table (:attr:`analysis.load.Dataset.trials`).
        setting_columns: columns that define a setting.
        controller_order: controllers to list first, in this order; the rest follow sorted.
        world_labels: a label per 3-D world (:func:`analysis.labels.world_labels`): a
            setting in such a world is labelled by what the world holds ("foliage (8
            trunks, 70 leaves), 5 N"), not by its ``n_objects`` (the world's count of bodies,
            or the planar default it does not use).
    """
    cols = list(setting_columns)
    grouped = trials.groupby(cols, sort=True, dropna=False)
    trial_setting = grouped.ngroup().to_numpy(np.int64)
    settings = grouped.size().reset_index()[cols]
    constant = {c: settings[c].iloc[0] for c in cols if settings[c].nunique() == 1}
    labelled = [c for c in cols if c not in constant or c in _ALWAYS_LABELLED]
    settings["label"] = [
        _label(row, labelled, world_labels or {})
        for _, row in settings.iterrows()  # one row per setting: a handful
    ]
    controllers = _controller_order(trials["controller"].astype(str), controller_order)
    ctrl_code = pd.Categorical(trials["controller"].astype(str), categories=controllers).codes
    raw = trial_setting * len(controllers) + ctrl_code.astype(np.int64)
    present, trial_cell = np.unique(raw, return_inverse=True)
    cells = pd.DataFrame(
        {
            "setting": present // len(controllers),
            "controller": [controllers[i] for i in present % len(controllers)],
        }
    )
    cells["label"] = settings["label"].to_numpy()[cells["setting"]] + " — " + cells["controller"]
    valid = (trials["outcome"].astype(str) != ERROR_OUTCOME).to_numpy()
    return Cells(
        tuple(cols), settings, controllers, cells, trial_setting, trial_cell.astype(np.int64),
        valid, constant,
    )
