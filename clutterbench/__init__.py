"""clutterbench: a campaign runner for reaching-in-clutter experiments.

This small package holds what every room of the project shares: the version and the
exception hierarchy. The rooms themselves are the top-level packages ``worlds``,
``controllers``, ``campaign`` and ``analysis``.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("clutterbench")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["__version__"]
