"""Where RECS Explorer keeps what it computes once: a per-user cache, never the package.

numba compiles the closed loop (:mod:`recs_model._kernel`, ``@njit(cache=True)``) and
keeps the machine code on disk. Left to itself it writes into the ``__pycache__`` folder
beside the source, that is into the installed package (site-packages). That breaks two
things: a later ``pip install -e .`` over a ``pip install .`` removes the package's files
but not numba's, and the folder left behind becomes a namespace package that hides the
editable install; and where site-packages is read-only (an image run as an unprivileged
user) every start compiles anew.

So the cache lives in a per-user cache directory instead:

- :func:`cache_dir`: ``RECS_CACHE_DIR`` if set, else ``platformdirs.user_cache_dir
  ("recs-explorer")`` (``~/.cache/recs-explorer`` on Linux, ``XDG_CACHE_HOME`` honoured);
- :func:`numba_cache_dir`: an explicitly set ``NUMBA_CACHE_DIR``, else
  ``cache_dir() / "numba"``;
- :func:`configure_numba_cache`: points numba there, creating the folder on demand. It
  must run before the first ``@njit(cache=True)`` is *decorated* (numba picks a
  function's cache folder when the decorator runs, not when it compiles).

How numba reads the setting (0.6x, ``numba/core/config.py``, ``numba/core/caching.py``):
``numba.config.CACHE_DIR`` is read from ``NUMBA_CACHE_DIR`` when numba is imported (and
re-read by a compile only if some ``NUMBA_*`` variable changed since); a function's cache
locator is chosen when its decorator runs, the first that can write of
``UserProvidedCacheLocator`` (``CACHE_DIR``), ``InTreeCacheLocator`` (``__pycache__``
beside the source), ``UserWideCacheLocator``. Measured with a cold cache in a temporary
folder: ``os.environ`` set before numba's first import works, set after it does not (the
files go in-tree); ``numba.config.CACHE_DIR`` set after the import works if it is set
before the decorator runs, not after (in-tree again, though nothing had compiled yet).
So :func:`configure_numba_cache` sets ``numba.config.CACHE_DIR``, which works whether or
not numba was imported first, right before the kernels are decorated. It leaves
``os.environ`` alone, so that a child process started with another ``RECS_CACHE_DIR``
gets that one (setting the environment would pass our ``NUMBA_CACHE_DIR`` down and
override it). Other ``cache=True`` functions decorated later in the same process, not
ours, use the same folder (in a subfolder per source folder, as numba names them).

A folder that cannot be created or written is never left to numba's fallbacks (which
would be the package's ``__pycache__`` again): a private temporary folder is used for
this process instead, with a warning naming the variable to set. It is private
(``mkdtemp``) and not reused because numba's cache files are pickles, which no other user
may be allowed to plant.
"""

from __future__ import annotations

import os
import tempfile
import warnings
from pathlib import Path

APP_NAME = "recs-explorer"
ENV_CACHE_DIR = "RECS_CACHE_DIR"
ENV_NUMBA_CACHE_DIR = "NUMBA_CACHE_DIR"


def _env(name: str) -> str:
    return os.environ.get(name, "").strip()


def _absolute(value: str) -> Path:
    return Path(value).expanduser().absolute()


def cache_dir() -> Path:
    """The base folder of RECS Explorer's caches (not created here).

    ``RECS_CACHE_DIR`` if set and not empty (made absolute), else the platform's per-user
    cache folder of ``recs-explorer`` (platformdirs).
    """
    override = _env(ENV_CACHE_DIR)
    if override:
        return _absolute(override)
    import platformdirs

    return Path(platformdirs.user_cache_dir(APP_NAME, appauthor=False))


def numba_cache_dir() -> Path:
    """The folder of numba's compiled code (not created here).

    An explicitly set ``NUMBA_CACHE_DIR`` (not empty) wins, as numba itself would have
    it; else ``cache_dir() / "numba"``.
    """
    explicit = _env(ENV_NUMBA_CACHE_DIR)
    if explicit:
        return _absolute(explicit)
    return cache_dir() / "numba"


def _usable(path: Path) -> bool:
    """Whether ``path`` exists or can be made, and takes a file (numba's own test)."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return False
    return True


def configure_numba_cache() -> Path:
    """Point numba's on-disk cache at :func:`numba_cache_dir`, created on demand.

    Sets ``numba.config.CACHE_DIR`` (not the environment); call it right before the
    first ``@njit(cache=True)`` is decorated. Returns the folder used. Calling it again
    is harmless (it re-reads the environment).
    """
    path = numba_cache_dir()
    if not _usable(path):
        fallback = Path(tempfile.mkdtemp(prefix=f"{APP_NAME}-numba-"))
        variable = ENV_NUMBA_CACHE_DIR if _env(ENV_NUMBA_CACHE_DIR) else ENV_CACHE_DIR
        warnings.warn(f"recs_model: cannot write the numba cache folder {path}; compiling "
                      f"into {fallback} for this process only (set {variable} to a "
                      "writable folder to keep the compiled code)",
                      RuntimeWarning, stacklevel=2)
        path = fallback
    from numba.core import config

    config.CACHE_DIR = str(path)
    return path
