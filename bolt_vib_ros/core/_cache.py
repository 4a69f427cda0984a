"""Where numba caches the project's compiled kernels, keyed by their source.

numba's ``cache=True`` misses a change to a function inlined from another file, so the core's
kernels are cached in ``core-<hash of every .py of core>`` under ``$NUMBA_CACHE_DIR`` (else
``$XDG_CACHE_HOME/bolt_vib_ros``, ``~/.cache/bolt_vib_ros``): a checkout, a colcon build and a
pip install of the same sources share it. Other kernels keep numba's default location; other
builds' directories are pruned.
"""

import hashlib
import os
import shutil
import time

from numba.core import caching

#: A cache directory of another build unused for this many days is removed.
STALE_DAYS = 14.0
#: At most this many build caches are kept (the most recently used).
KEEP = 8

_CORE_DIR = os.path.dirname(os.path.abspath(__file__))


def source_hash():
    """Return a short hash of the source files of the project's kernels."""
    digest = hashlib.sha1()
    for name in sorted(n for n in os.listdir(_CORE_DIR) if n.endswith('.py')):
        digest.update(name.encode())
        with open(os.path.join(_CORE_DIR, name), 'rb') as fh:
            digest.update(fh.read())
    return digest.hexdigest()[:12]


def cache_base():
    """The folder that holds the ``core-<hash>`` cache directories."""
    base = os.environ.get('NUMBA_CACHE_DIR')
    if base:
        return base
    xdg = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    return os.path.join(xdg, 'bolt_vib_ros')


def cache_dir():
    """Return the numba cache directory of this build of the project's kernels."""
    return os.path.join(cache_base(), 'core-' + source_hash())


class ProjectCacheLocator(caching.UserProvidedCacheLocator):
    """numba cache locator for the project's kernels only, keyed by their content."""

    _dir = None
    _stamp = None

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = os.path.join(self._dir, 'kernels')

    def get_source_stamp(self):
        """The hash of the core's sources, not numba's (mtime, size) of this file."""
        return self._stamp

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            in_core = os.path.commonpath([os.path.abspath(py_file), _CORE_DIR]) == _CORE_DIR
        except ValueError:     # different drives
            in_core = False
        if cls._dir is None or not in_core or not os.path.exists(py_file):
            return None
        locator = cls(py_func, py_file)
        try:
            locator.ensure_cache_path()
        except OSError:
            return None       # not writable: numba's next locator decides
        return locator


def prune(base, keep_name, now=None):
    """Remove (and list) the ``core-*`` folders under ``base`` but ``keep_name`` unused for
    ``STALE_DAYS``, or for a day and beyond the ``KEEP`` most recent."""
    now = time.time() if now is None else now
    try:
        entries = [e for e in os.scandir(base) if e.is_dir() and e.name.startswith('core-')
                   and e.name != keep_name]
    except OSError:
        return []
    entries.sort(key=lambda e: e.stat().st_mtime, reverse=True)
    removed = []
    for rank, entry in enumerate(entries, start=1):
        age_days = (now - entry.stat().st_mtime) / 86400.0
        if age_days > STALE_DAYS or (rank >= KEEP and age_days > 1.0):
            shutil.rmtree(entry.path, ignore_errors=True)
            if not os.path.exists(entry.path):
                removed.append(entry.path)
    return removed


def install():
    """Direct the project's kernels to :func:`cache_dir` (before any of them compiles); return
    it, or ``None`` if it cannot be created (numba's default locations then)."""
    path = cache_dir()
    try:
        os.makedirs(path, exist_ok=True)
        os.utime(path)       # "used now", for pruning
    except OSError:
        return None
    ProjectCacheLocator._dir = path
    ProjectCacheLocator._stamp = os.path.basename(path)
    classes = caching.CacheImpl._locator_classes
    if ProjectCacheLocator not in classes:
        classes.insert(0, ProjectCacheLocator)
    prune(cache_base(), os.path.basename(path))
    return path
