"""The launch files under the upstream ``ros2 launch``, checked with ``ros2 node/param/topic``.

Runs only where the ``ros2`` command line (ros2cli, launch, launch_ros) is on the PATH and this
package is installed in the sourced workspace (``ros2 pkg prefix bolt_vib_ros``); CI has neither
(docs/node.md, "Launch files", shows how to build them and the figures of a run). Each launch is
stopped as a terminal's Ctrl-C does: SIGINT twice to its process group.
"""

import os
import shutil
import signal
import subprocess
import time

import pytest

from conftest import REPO, subprocess_env


def _ros2_ready():
    if shutil.which('ros2') is None:
        return 'the ros2 command line is not on the PATH (docs/node.md: Launch files)'
    try:
        found = subprocess.run(['ros2', 'pkg', 'prefix', 'bolt_vib_ros'], capture_output=True,
                               text=True, timeout=60, env=subprocess_env())
    except subprocess.TimeoutExpired:
        return 'ros2 pkg prefix timed out'
    if found.returncode != 0:
        return 'bolt_vib_ros is not installed in the sourced workspace (colcon build)'
    return None


REASON = _ros2_ready()
pytestmark = pytest.mark.skipif(REASON is not None, reason=str(REASON))


def _ros2(*args, timeout=60):
    out = subprocess.run(['ros2', *args], capture_output=True, text=True, timeout=timeout,
                         env=subprocess_env())
    return out.stdout + out.stderr


def _until(check, timeout):
    """Call ``check()`` until it returns a true value or ``timeout`` s pass; its last value."""
    deadline = time.monotonic() + timeout
    value = check()
    while not value and time.monotonic() < deadline:
        time.sleep(1.0)
        value = check()
    return value


class _Launch:
    def __init__(self, tmp_path, *args):
        self.log = tmp_path / 'launch.log'
        with open(self.log, 'w') as fh:
            self.proc = subprocess.Popen(['ros2', 'launch', 'bolt_vib_ros', *args],
                                         stdout=fh, stderr=subprocess.STDOUT, cwd=REPO,
                                         env=subprocess_env(), start_new_session=True)

    def nodes(self):
        return set(_ros2('node', 'list').split())

    def ctrl_c_twice(self, timeout=30.0):
        for _ in range(2):
            if self.proc.poll() is None:
                os.killpg(self.proc.pid, signal.SIGINT)
                time.sleep(0.2)
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            pytest.fail(f'ros2 launch did not stop: {self.log.read_text()}')

    def text(self):
        return self.log.read_text(errors='replace')


def _param(node, name):
    return _ros2('param', 'get', node, name).strip()


@pytest.mark.parametrize('with_file', [False, True])
def test_sim_launch(tmp_path, with_file):
    args = ['sim.launch.py', 'preload:=45.0']
    if with_file:
        params = tmp_path / 'p.yaml'
        params.write_text('/**:\n  ros__parameters:\n    accel_amplitude: 500.0\n')
        args.append(f'params_file:={params}')
    run = _Launch(tmp_path, *args)
    try:
        assert _until(lambda: '/bolt_sim' in run.nodes(), 60), run.text()
        assert _param('/bolt_sim', 'preload') == 'Double value is: 45.0'
        accel = '500.0' if with_file else '750.0'
        assert _param('/bolt_sim', 'accel_amplitude') == f'Double value is: {accel}'
        assert 'Publisher count: 1' in _ros2('topic', 'info', '/clock')
    finally:
        code = run.ctrl_c_twice()
    assert code == 0, run.text()
    assert 'Traceback' not in run.text()


def test_multi_launch_three_bolts_one_clock(tmp_path):
    run = _Launch(tmp_path, 'multi.launch.py', 'count:=3')
    want = {f'/bolt_{i}/bolt_sim' for i in (1, 2, 3)}
    try:
        assert _until(lambda: want <= run.nodes(), 90), run.text()
        assert 'Publisher count: 1' in _ros2('topic', 'info', '/clock')
        assert _param('/bolt_3/bolt_sim', 'publish_clock') == 'Boolean value is: False'
        assert _param('/bolt_1/bolt_sim', 'publish_clock') == 'Boolean value is: True'
    finally:
        code = run.ctrl_c_twice()
    assert code == 0, run.text()
    assert 'Traceback' not in run.text()


def test_monitored_launch(tmp_path):
    run = _Launch(tmp_path, 'monitored.launch.py', 'bolts:=bolt_1,bolt_2', 'preloads:=45.0,20.0')
    want = {'/bolt_1/bolt_sim', '/bolt_1/bolt_monitor', '/bolt_2/bolt_sim', '/bolt_2/bolt_monitor'}
    try:
        assert _until(lambda: want <= run.nodes(), 90), run.text()
        assert _param('/bolt_2/bolt_sim', 'preload') == 'Double value is: 20.0'
        assert _param('/bolt_1/bolt_sim', 'preload') == 'Double value is: 45.0'
    finally:
        code = run.ctrl_c_twice()
    assert code == 0, run.text()
    assert 'Traceback' not in run.text()
