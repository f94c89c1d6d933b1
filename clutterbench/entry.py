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

Hydra's own refusals (an override that does not parse, an unknown key, a value of the wrong
type, a missing config group option) end the same way, through :func:`run_hydra_app`:
status :data:`REFUSED` and one line, instead of Hydra's several lines and status 1. Every
command is a Hydra app; :func:`refuse_old_flags` answers the flags they took before.
"""

from __future__ import annotations

import contextlib
import errno
import os
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, NoReturn

import yaml

from clutterbench.errors import ClutterbenchError, DatasetError

__all__ = ["REFUSED", "BUSY", "DISK_FULL", "DISK_FULL_ERRORS", "refuse", "disk_full",
           "exit_on_error", "hydra_message", "unknown_key_message", "short_path", "run_hydra_app",
           "refuse_old_flags"]

#: Exit status of a command that refused its configuration, command line or dataset
#: before running anything (README, "Faults").
REFUSED = 2
#: Exit status of a command that left work to another live process holding it (a claimed
#: trial, a tuning run's lock) (README, "Faults").
BUSY = 4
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


def disk_full(prog: str, err: OSError, kept: str = "") -> NoReturn:
    """End the process on a full device: one line naming the path and what was kept and
    lost, status :data:`DISK_FULL`, no traceback.

    Args:
        kept: what was kept and lost, e.g. "the 40 trials of earlier batches are stored;
            the batch of 10 being written was not".
    """
    path = short_path(err.filename) if err.filename else "(unknown path)"
    what = f"; {kept}" if kept else ""
    print(f"{prog}: error: {path}: {err.strerror or 'no space left on device'} (disk full)"
          f"{what}; free some space and run the same command again", file=sys.stderr,
          flush=True)
    sys.exit(DISK_FULL)


@contextlib.contextmanager
def exit_on_error(prog: str, code: int = REFUSED, *, kept: str = "",
                  where: str | Path = "") -> Iterator[None]:
    """Run the ``with`` block; a :class:`ClutterbenchError` raised in it ends the process
    through :func:`refuse` (one line, exit status ``code``), and so does an OSError on a
    path that cannot be used (not writable, a name too long...); a full device ends it
    through :func:`disk_full`, its line saying ``kept`` (what was kept and lost) and naming
    ``where`` when the error names no file. Other exceptions pass."""
    try:
        yield
    except ClutterbenchError as err:
        refuse(prog, err, code)
    except OSError as err:
        if err.filename is None and where and err.errno is not None:
            err = OSError(err.errno, os.strerror(err.errno), str(where))
        _end_on_os_error(prog, err, code, kept)
        raise


_HYDRA_NOTES = ("full_key:", "reference_type=", "object_type=",
                "Set the environment variable HYDRA_FULL_ERROR")


def hydra_message(err: BaseException) -> str:
    """One line from a Hydra or OmegaConf error and its causes: their lines joined, without
    the bookkeeping lines (``full_key: ...``, ``object_type=...``, the config search path).
    """
    from hydra.errors import OverrideParseException

    if isinstance(err, OverrideParseException):
        first = str(err).splitlines()[0].split(":")[0] if str(err) else "syntax error"
        return (f"cannot parse the override {err.override!r} ({first}); quote a value with "
                "characters other than letters, digits and ._-/ (e.g. "
                "'store.path=\"results/é\"'), see "
                "https://hydra.cc/docs/advanced/override_grammar/basic/")
    lines: list[str] = []
    seen: BaseException | None = err
    while seen is not None and len(lines) < 40:
        for line in str(seen).splitlines():
            line = line.strip()
            if line.startswith("Config search path"):
                break
            if line and not line.startswith(_HYDRA_NOTES) and line not in lines:
                lines.append(line)
        seen = seen.__cause__
    out, listing = "", False
    for line in lines:
        if not out:
            out = line
        elif listing:
            out += ", " + line
        elif out.endswith(":"):
            out += " " + line
            listing = True
        else:
            out += (" " if out.endswith((".", ";")) else "; ") + line
    return out or type(err).__name__


def unknown_key_message(err: BaseException, args: list[str]) -> str | None:
    """For Hydra's refusal of ``key=value`` whose key no schema declares (``Could not
    override 'campaign.n_trail'. To append to your config use +campaign.n_trail=2``), the
    project's own message: the key, its value and the nearest declared key
    (:func:`clutterbench.keys.nearest_hint`), as :func:`clutterbench.keys.check_known_keys`
    says it of ``+campaign.n_trail=2``. None for any other error, or a key under a node
    without a schema (Hydra's message stands then)."""
    import dataclasses

    from omegaconf.errors import ConfigAttributeError, ConfigKeyError

    from clutterbench.errors import ConfigError
    from clutterbench.keys import nearest_hint

    seen: BaseException | None = err
    while seen is not None and not isinstance(seen, ConfigKeyError | ConfigAttributeError):
        seen = seen.__cause__ or seen.__context__
    if (not isinstance(seen, ConfigKeyError | ConfigAttributeError) or not seen.full_key
            or seen.key is None or "Could not override" not in str(err)):
        return None
    schema = seen.object_type
    if schema is None or not dataclasses.is_dataclass(schema):
        return None
    full_key = str(seen.full_key)
    prefix = full_key[:-len(str(seen.key))]
    given = [a.split("=", 1)[1] for a in args
             if "=" in a and a.split("=", 1)[0].lstrip("~+") == full_key]
    hint = nearest_hint(str(seen.key), [f.name for f in dataclasses.fields(schema)], prefix)
    value: Any = given[-1] if given else "…"
    with contextlib.suppress(yaml.YAMLError):
        value = yaml.safe_load(value)  # 2 as 2, as the "+key" refusal shows it
    return str(ConfigError(full_key, value, "is not a key of the configuration" + hint))


def short_path(path: object, keep: int = 80) -> str:
    """``path`` as text, its middle elided when longer than ``2 * keep`` characters."""
    text = str(path)
    if len(text) <= 2 * keep:
        return text
    return f"{text[:keep]}...{text[-keep:]} ({len(text)} characters)"


#: OSError numbers that mean a path given by the user cannot be used: a refusal, not a bug.
_PATH_ERRORS = {errno.ENAMETOOLONG, errno.ENOTDIR, errno.EACCES, errno.EPERM, errno.EROFS,
                errno.ELOOP, errno.EEXIST, errno.EISDIR}
#: OSError numbers of a full device (or quota).
DISK_FULL_ERRORS = {errno.ENOSPC, errno.EDQUOT}


def _end_on_os_error(prog: str, err: OSError, code: int, kept: str = "") -> None:
    """End the process for an OSError that is no bug: a full device (:func:`disk_full`)
    or a path that cannot be used (one line naming it, status ``code``); return otherwise.
    """
    if err.errno in DISK_FULL_ERRORS:
        disk_full(prog, err, kept)
    if err.errno in _PATH_ERRORS and err.filename:
        print(f"{prog}: error: {short_path(err.filename)}: {err.strerror}", file=sys.stderr,
              flush=True)
        sys.exit(code)


def _is_hydra_refusal(err: BaseException) -> bool:
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    return isinstance(err, HydraException | OmegaConfBaseException)


#: Hydra's flags that take the next word as their value.
_FLAGS_WITH_VALUE = {"--config-dir", "-cd", "--config-path", "-cp", "--config-name", "-cn",
                     "--cfg", "-c", "--package", "-p", "--info", "-i",
                     "--experimental-rerun"}


def _refuse_bare_words(prog: str, args: list[str], code: int) -> None:
    """A word that is neither a flag, a flag's value nor a ``key=value`` override (e.g.
    ``clutter-report results/x``): one line saying what was meant, status ``code``
    (Hydra's own message is about its override grammar)."""
    after_flag = False
    for word in args:
        if after_flag:
            after_flag = False
            continue
        if word.startswith("-"):
            after_flag = word in _FLAGS_WITH_VALUE
            continue
        if "=" not in word:
            hint = (f"; did you mean store.path={word}?" if "/" in word or Path(word).is_dir()
                    else "")
            print(f"{prog}: error: {word!r} is not an override: settings are key=value "
                  f"(see {prog} --help){hint}", file=sys.stderr, flush=True)
            sys.exit(code)


def refuse_old_flags(prog: str, args: list[str], replaced: dict[str, str],
                     example: str) -> None:
    """A flag of a command from before it took Hydra overrides: one line naming what
    replaced it (``replaced[flag]``) and an ``example`` command line, status
    :data:`REFUSED`."""
    for word in args:
        flag = word.split("=", 1)[0]
        if flag in replaced:
            print(f"{prog}: error: {flag} is gone: {prog} takes key=value overrides, "
                  f"{replaced[flag]} (e.g. {example})", file=sys.stderr, flush=True)
            sys.exit(REFUSED)


#: The resolver a help template names a config file's text by: ``${config_text:trial.yaml}``.
HELP_RESOLVER = "config_text"


def config_text(name: str) -> str:
    """The text of ``conf/<name>`` with its comments, up to its ``hydra:`` node (Hydra's
    settings: the help template itself), for ``--help``: Hydra's ``$CONFIG`` is the
    composed config, which has lost every comment. ``$`` is doubled: the help template is a
    :class:`string.Template`, which would read ``${...}`` as its own."""
    from importlib.resources import files

    text = (files("conf") / name).read_text(encoding="utf-8")
    kept: list[str] = []
    for line in text.splitlines():
        if line.startswith("hydra:"):
            break
        kept.append(line)
    return "\n".join(kept).rstrip().replace("$", "$$")


def _register_help_resolver() -> None:
    from omegaconf import OmegaConf

    if not OmegaConf.has_resolver(HELP_RESOLVER):
        OmegaConf.register_new_resolver(HELP_RESOLVER, config_text)


def run_hydra_app(prog: str, app: Callable[[], Any], code: int = REFUSED) -> Any:
    """Call a ``@hydra.main`` function; a refusal of Hydra's (the command line or the config
    composed from it, found before or while the app runs) ends the process with one line,
    ``<prog>: error: ...``, and status ``code``. With ``HYDRA_FULL_ERROR=1`` set by the
    user, Hydra's full traceback is kept instead. Other exceptions pass, as do the app's own
    exits.
    """
    _refuse_bare_words(prog, sys.argv[1:], code)
    _register_help_resolver()  # --help prints the primary config file with its comments
    before = os.environ.get("HYDRA_FULL_ERROR")
    # Only "1" asks Hydra for its traceback (HYDRA_FULL_ERROR=0 is Hydra's default, spelled
    # out): otherwise Hydra raises its errors here instead of printing them and exiting 1.
    user_full = before == "1"
    os.environ["HYDRA_FULL_ERROR"] = "1"
    try:
        return app()
    except Exception as err:
        if isinstance(err, OSError) and not _is_hydra_refusal(err):
            # Hydra's own folders (run folder, its config copies): a full disk, a bad path.
            _end_on_os_error(prog, err, code, "Hydra's run folder could not be written")
        if user_full or not _is_hydra_refusal(err):
            raise
        print(f"{prog}: error: {unknown_key_message(err, sys.argv[1:]) or hydra_message(err)}",
              file=sys.stderr, flush=True)
        sys.exit(code)
    finally:
        if before is None:
            os.environ.pop("HYDRA_FULL_ERROR", None)
        else:
            os.environ["HYDRA_FULL_ERROR"] = before
