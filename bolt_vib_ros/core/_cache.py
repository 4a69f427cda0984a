"""Where numba caches the compiled kernels, keyed by the core's source.

numba's ``cache=True`` invalidates a cached function only when the file that
defines it changes, not when a function it calls (in another file) does: a
kernel in ``integrator.py`` would keep the old ``model.bolt_forces`` inlined.
To rule that out, the cache directory is named after a hash of every source
file of this subpackage, so any edit compiles afresh and a released install
loads its own cache. The base directory is ``$NUMBA_CACHE_DIR`` if set, else
``$XDG_CACHE_HOME/bolt_vib_ros`` (``~/.cache/bolt_vib_ros``).
"""

import hashlib
import os


def source_hash():
    """Return a short hash of the ``.py`` files of ``bolt_vib_ros.core``."""
    here = os.path.dirname(os.path.abspath(__file__))
    digest = hashlib.sha1()
    for name in sorted(os.listdir(here)):
        if name.endswith('.py'):
            digest.update(name.encode())
            with open(os.path.join(here, name), 'rb') as fh:
                digest.update(fh.read())
    return digest.hexdigest()[:12]


def cache_dir():
    """Return the numba cache directory of this build of the core."""
    base = os.environ.get('NUMBA_CACHE_DIR')
    if not base:
        xdg = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'),
                                                               '.cache')
        base = os.path.join(xdg, 'bolt_vib_ros')
    return os.path.join(base, 'core-' + source_hash())


def configure():
    """Point numba's cache at :func:`cache_dir` (call before any ``@njit(cache=True)``)."""
    from numba import config
    path = cache_dir()
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        return None
    config.CACHE_DIR = path
    return path
