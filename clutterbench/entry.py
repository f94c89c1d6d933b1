"""How every console command of the project ends on an error it expected.

An expected error is a :class:`~clutterbench.errors.ClutterbenchError`: a bad value, a
dataset that cannot be used. Its message already names the key or the file and says what to
do, so the command prints it as one line, ``<prog>: error: <message>`` (``dataset error``
for a :class:`~clutterbench.errors.DatasetError`), with no traceback, and exits with a
status that says nothing was run: :data:`REFUSED` unless the command documents another
(``clutter-campaign``'s codes are in :mod:`campaign.status`). Anything else is a bug and
keeps its traceback.

    with exit_on_error("clutter-tune"):
        run(cfg)
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator
from typing import NoReturn

from clutterbench.errors import ClutterbenchError, DatasetError

__all__ = ["REFUSED", "DISK_FULL", "refuse", "exit_on_error"]

#: Exit status of a command that refused its configuration, command line or dataset
#: before running anything (README, "Faults").
REFUSED = 2
#: Exit status of every command that stopped because a device was full (README, "Faults").
DISK_FULL = 5


def refuse(prog: str, err: ClutterbenchError, code: int = REFUSED, *,
           context: str = "") -> NoReturn:
    """Print ``err`` as one line on stderr and exit the process with ``code``.

    Args:
        prog: the command's name, first on the line (``clutter-report``).
        err: the error; its message names the bad key or file.
        code: the exit status.
        context: appended to the message, e.g. which cell of a sweep was refused.
    """
    kind = "dataset error" if isinstance(err, DatasetError) else "error"
    print(f"{prog}: {kind}: {err}{context}", file=sys.stderr, flush=True)
    sys.exit(code)


@contextlib.contextmanager
def exit_on_error(prog: str, code: int = REFUSED) -> Iterator[None]:
    """Run the ``with`` block; a :class:`ClutterbenchError` raised in it ends the process
    through :func:`refuse` (one line, exit status ``code``). Other exceptions pass."""
    try:
        yield
    except ClutterbenchError as err:
        refuse(prog, err, code)
