"""The numba cache is scoped to the project's kernels (issue 10, item 13), no rclpy."""

import os
import shutil
import subprocess
import sys
import textwrap
import time

from bolt_vib_ros.core import _cache

_CHILD = textwrap.dedent('''
    import os, sys, glob
    first = sys.argv[1]
    import numba
    before = numba.config.CACHE_DIR
    if first == 'base_input':
        from bolt_vib_ros.core import base_input
        import numpy as np
        base_input._tangent(np.arange(4.0), np.arange(4.0), 4, 1)
    from bolt_vib_ros.core import BoltParameters, _cache
    from bolt_vib_ros.core.model import bolt_forces
    bolt_forces(BoltParameters().to_array(), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    sys.path.insert(0, sys.argv[2])
    import user_kernel
    user_kernel.double(2.0)
    # The folder install() chose at import (cache_dir() now would hash the sources again:
    # another one if core was edited meanwhile: what failed a test-bounds run, issue 19).
    chosen = _cache.ProjectCacheLocator._dir
    assert os.path.dirname(chosen) == _cache.cache_base(), chosen
    assert os.path.basename(chosen).startswith('core-'), chosen
    project = sorted(os.path.basename(p) for p in glob.glob(
        os.path.join(chosen, '*', '*.nbi')))
    user = sorted(os.path.basename(p) for p in glob.glob(
        os.path.join(sys.argv[2], '__pycache__', '*.nbi')))
    print(repr(before), repr(numba.config.CACHE_DIR))
    print(' '.join(project))
    print(' '.join(user))
''')


def _run(tmp_path, first):
    user = tmp_path / 'user'
    user.mkdir()
    (user / 'user_kernel.py').write_text(
        'from numba import njit\n\n\n@njit(cache=True)\ndef double(x):\n    return 2.0 * x\n')
    env = {k: v for k, v in os.environ.items() if k != 'NUMBA_CACHE_DIR'}
    env['XDG_CACHE_HOME'] = str(tmp_path / 'xdg')
    r = subprocess.run([sys.executable, '-c', _CHILD, first, str(user)], env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout.strip().splitlines()


def test_project_kernels_cache_in_the_project_folder_and_user_kernels_do_not(tmp_path):
    config, project, user = _run(tmp_path, 'core')
    before, after = config.split()
    assert before == after              # numba.config.CACHE_DIR untouched
    assert 'bolt_forces' in project and 'double' not in project
    assert 'double' in user             # the user's kernel: numba's default location


def test_base_input_imported_first_caches_with_the_core(tmp_path):
    _, project, _ = _run(tmp_path, 'base_input')
    assert '_tangent' in project and 'bolt_forces' in project


def test_stale_build_caches_are_pruned(tmp_path):
    now = time.time()
    for name, age_days in (('core-old', 30), ('core-recent', 0.1), ('core-current', 60),
                           ('other-old', 30)):
        (tmp_path / name).mkdir()
        os.utime(tmp_path / name, (now - age_days * 86400, now - age_days * 86400))
    removed = _cache.prune(str(tmp_path), 'core-current', now=now)
    assert removed == [str(tmp_path / 'core-old')]
    assert sorted(os.listdir(tmp_path)) == ['core-current', 'core-recent', 'other-old']


_COPY_CHILD = textwrap.dedent('''
    import sys
    sys.path.insert(0, sys.argv[1])
    import bolt_vib_ros.core as core
    assert core.__file__.startswith(sys.argv[1]), core.__file__
    from bolt_vib_ros.core import BoltParameters
    from bolt_vib_ros.core.model import bolt_forces
    bolt_forces(BoltParameters().to_array(), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    print(sum(bolt_forces.stats.cache_hits.values()),
          sum(bolt_forces.stats.cache_misses.values()))
''')


def test_copies_of_the_same_sources_share_one_cache(tmp_path):
    """A checkout, a colcon build and a pip install of the same core (other folders, other
    mtimes) load what one of them compiled: the warm-up of issue 20 serves them all."""
    package = os.path.dirname(os.path.dirname(os.path.abspath(_cache.__file__)))
    env = {k: v for k, v in os.environ.items() if k not in ('PYTHONPATH',)}
    env['NUMBA_CACHE_DIR'] = str(tmp_path / 'cache')
    counts = []
    for name in ('first', 'second'):
        shutil.copytree(package, tmp_path / name / 'bolt_vib_ros',
                        ignore=shutil.ignore_patterns('__pycache__'))
        time.sleep(0.01)                     # the second copy: other mtimes too
        r = subprocess.run([sys.executable, '-c', _COPY_CHILD, str(tmp_path / name)],
                           env=env, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr[-2000:]
        counts.append(tuple(int(v) for v in r.stdout.split()))
    assert counts[0] == (0, 1)              # compiled once, in the first copy
    assert counts[1] == (1, 0)              # loaded, not compiled, in the second
