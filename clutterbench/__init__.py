"""clutterbench: a campaign runner for reaching-in-clutter experiments.

This small package holds what every room of the project shares: the version, the
exception hierarchy (:mod:`clutterbench.errors`) and how a command ends on one of its errors
(:mod:`clutterbench.entry`). The rooms themselves are the top-level packages ``worlds``,
``controllers``, ``campaign`` and ``analysis``.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("clutterbench")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["__version__"]
