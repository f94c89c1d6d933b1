"""The command lines the project prints for a user to paste (a trial's replay in the report,
the run that answers what a table lacks): ``prog key=value ...``, quoted so that a shell
and Hydra read back exactly these values, whatever a store's path holds.

    >>> command_line("clutter-trial", {"store.path": "/data/my store", "trial.key": "ab12"})
    "clutter-trial 'store.path=/data/my store' trial.key=ab12"
"""

from __future__ import annotations

import re
import shlex
from collections.abc import Mapping

__all__ = ["hydra_override", "command_line"]


def _quoted(text: str) -> str:
    """``text`` in Hydra's quotes: double ones (which a shell's single quotes then hold
    as they are) unless it holds one; inside, a run of backslashes before the quote (or
    before the closing one) doubled and the quote escaped, the only places Hydra reads a
    backslash as an escape."""
    q = "'" if '"' in text else '"'

    def escape(m: re.Match[str]) -> str:
        return m.group(1) * 2 + ("\\" + q if m.group(2) else "")

    return q + re.sub(rf"(\\*)({q}|$)", escape, text) + q


def hydra_override(key: str, value: object) -> str:
    """``key=value`` as Hydra reads back ``value``'s text: as it is when Hydra's grammar
    reads it so (asked of Hydra's own parser), else quoted (``key="a,b"``: ``,`` would be
    a sweep, ``[`` a list, ``null`` None, ``1.5`` a number)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    text = str(value)
    plain = f"{key}={text}"
    try:
        if OverridesParser.create().parse_override(plain).value() == text:
            return plain
    except HydraException:  # the grammar refuses the plain form
        pass
    return f"{key}={_quoted(text)}"


def command_line(prog: str, overrides: Mapping[str, object]) -> str:
    """``prog key=value ...``, each argument quoted for a POSIX shell (:func:`shlex.quote`)
    and for Hydra (:func:`hydra_override`): pasted into a shell, it runs with exactly these
    values (a store path with a space or a comma included)."""
    return " ".join([prog, *(shlex.quote(hydra_override(k, v)) for k, v in overrides.items())])
