"""sim_node as a process: clean exit on SIGTERM and SIGINT, and the colcon-installed executable.

The venv's python re-executes itself once at start-up (a .pth hook) and the
first run of a fresh install compiles the numba kernels, hence the generous
start-up timeouts; the shutdown bound (2 s) is the contract.
"""

import os
import py_compile
import signal
import subprocess
import sys
import time

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VENV_BIN = os.path.dirname(sys.executable)


def _env(**extra):
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.update(extra)
    return env


def _wait_for_text(path, text, proc, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with open(path, errors='replace') as fh:
            if text in fh.read():
                return True
        if proc.poll() is not None:
            return False
        time.sleep(0.05)
    return False


def _stop(proc, sig, bound):
    proc.send_signal(sig)
    started = time.monotonic()
    try:
        code = proc.wait(timeout=bound)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        pytest.fail(f'sim_node did not exit within {bound} s of {sig!r}')
    return code, time.monotonic() - started


@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGINT])
def test_python_m_exits_cleanly(tmp_path, sig):
    err = tmp_path / 'stderr.txt'
    with open(err, 'w') as fh:
        proc = subprocess.Popen(
            [sys.executable, '-m', 'bolt_vib_ros.sim_node', '--ros-args', '-p',
             'publish_rate:=100.0'],
            cwd=REPO, env=_env(PYTHONPATH=REPO), stdout=subprocess.DEVNULL, stderr=fh)
    try:
        assert _wait_for_text(err, 'bolt_sim started', proc, 60.0), err.read_text()
        time.sleep(0.5)                           # spinning, timers running
        code, took = _stop(proc, sig, 2.0)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = err.read_text()
    assert code == 0, text
    assert 'Traceback' not in text, text
    assert took < 2.0


def test_launch_file_compiles():
    path = os.path.join(REPO, 'launch', 'sim.launch.py')
    py_compile.compile(path, doraise=True)
    source = open(path).read()
    assert "executable='sim_node'" in source and 'params.yaml' in source
    try:
        import launch_ros  # noqa: F401
    except ImportError:
        return                                    # no launch here: the syntax check has to do
    import importlib.util
    spec = importlib.util.spec_from_file_location('sim_launch', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.generate_launch_description().entities


def test_colcon_install_runs(tmp_path, ros_context):
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import SingleThreadedExecutor

    from conftest import spin_until

    env = _env(PATH=VENV_BIN + os.pathsep + os.environ.get('PATH', ''))
    env.pop('PYTHONPATH', None)
    build = subprocess.run(
        [os.path.join(VENV_BIN, 'colcon'), '--log-base', str(tmp_path / 'log'), 'build',
         '--base-paths', REPO, '--packages-select', 'bolt_vib_ros',
         '--build-base', str(tmp_path / 'build'), '--install-base', str(tmp_path / 'install')],
        cwd=str(tmp_path), env=env, capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    prefix = tmp_path / 'install' / 'bolt_vib_ros'
    for rel in ('share/bolt_vib_ros/package.xml', 'share/bolt_vib_ros/config/params.yaml',
                'share/bolt_vib_ros/launch/sim.launch.py',
                'share/ament_index/resource_index/packages/bolt_vib_ros',
                'lib/bolt_vib_ros/sim_node'):
        assert (prefix / rel).exists(), rel
    site = prefix / 'lib' / f'python{sys.version_info.major}.{sys.version_info.minor}' \
        / 'site-packages'
    assert (site / 'bolt_vib_ros' / 'sim_node.py').exists()

    # Run the installed executable with the installed package only (not the source tree).
    run_env = dict(env, PYTHONPATH=str(site), AMENT_PREFIX_PATH=str(prefix))
    err = tmp_path / 'stderr.txt'
    with open(err, 'w') as fh:
        proc = subprocess.Popen(
            [str(prefix / 'lib' / 'bolt_vib_ros' / 'sim_node'), '--ros-args', '--params-file',
             str(prefix / 'share' / 'bolt_vib_ros' / 'config' / 'params.yaml')],
            cwd=str(tmp_path), env=run_env, stdout=subprocess.DEVNULL, stderr=fh)
    probe = rclpy.create_node('install_probe', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(probe)
    got = []
    probe.create_subscription(WrenchStamped, 'clamp_force', got.append, 100)
    try:
        assert spin_until(executor, lambda: len(got) >= 20 or proc.poll() is not None, 90.0)
        assert len(got) >= 20, err.read_text()
        assert all(abs(m.wrench.force.z - 20.0) < 10.0 for m in got)
        code, took = _stop(proc, signal.SIGINT, 2.0)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        executor.shutdown()
        probe.destroy_node()
    text = err.read_text()
    assert code == 0, text
    assert 'Traceback' not in text, text
    assert 'bolt_sim started' in text
