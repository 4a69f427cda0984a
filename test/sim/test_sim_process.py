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

from conftest import REPO, subprocess_env as _env, wait_for_text as _wait_for_text

VENV_BIN = os.path.dirname(sys.executable)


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
            [sys.executable, '-m', 'bolt_vib_ros.sim.node', '--ros-args', '-p',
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


@pytest.mark.parametrize('name', ['sim.launch.py', 'multi.launch.py'])
def test_launch_file_compiles(name):
    path = os.path.join(REPO, 'launch', name)
    py_compile.compile(path, doraise=True)
    source = open(path).read()
    assert "executable='sim_node'" in source and 'params.yaml' in source
    assert 'OpaqueFunction(function=_nodes)' in source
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


# ---------------------------------------------------------------------- repeated signals

def _start_node(tmp_path, name, *args, code=None):
    err = tmp_path / f'{name}.txt'
    cmd = ([sys.executable, '-c', code] if code else
           [sys.executable, '-m', 'bolt_vib_ros.sim.node']) + list(args)
    with open(err, 'w') as fh:
        proc = subprocess.Popen(cmd, cwd=REPO, env=_env(PYTHONPATH=REPO),
                                stdout=subprocess.DEVNULL, stderr=fh)
    assert _wait_for_text(err, 'bolt_sim started', proc, 60.0), err.read_text()
    return proc, err


def _double_signal_trials(tmp_path, trials, sigs):
    """Start the node, send two signals 1-50 ms apart; return (exit code, stderr) per trial."""
    results = []
    for i in range(trials):
        proc, err = _start_node(tmp_path, f'trial{i}', '--ros-args', '-p', 'status_period:=0.0')
        try:
            time.sleep(0.2 + 0.05 * (i % 5))
            proc.send_signal(sigs[0])
            time.sleep(0.001 + 0.049 * i / max(trials - 1, 1))      # 1 .. 50 ms
            if proc.poll() is None:
                proc.send_signal(sigs[1])
            if i % 3 == 0 and proc.poll() is None:
                proc.send_signal(sigs[1])                           # and a third
            code = proc.wait(timeout=5.0)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        results.append((code, err.read_text()))
    return results


def test_repeated_ctrl_c_during_shutdown_exits_0():
    """A terminal's Ctrl-C under ros2 launch: SIGINT, then SIGINT again 1-50 ms later."""
    import tempfile
    import pathlib
    with tempfile.TemporaryDirectory() as d:
        results = _double_signal_trials(pathlib.Path(d), 4, (signal.SIGINT, signal.SIGINT))
    bad = [(c, t) for c, t in results if c != 0 or 'Traceback' in t]
    assert not bad, bad[0]


@pytest.mark.slow
@pytest.mark.parametrize('sigs', [(signal.SIGINT, signal.SIGINT),
                                  (signal.SIGINT, signal.SIGTERM)])
def test_repeated_signals_20_trials(tmp_path, sigs):
    results = _double_signal_trials(tmp_path, 20, sigs)
    clean = sum(1 for c, t in results if c == 0 and 'Traceback' not in t)
    print(f'{sigs[0].name} then {sigs[1].name} 1-50 ms later: {clean} of 20 clean exits')
    assert clean == 20, next((c, t) for c, t in results if c != 0 or 'Traceback' in t)


def test_an_error_during_shutdown_exits_non_zero_with_its_message(tmp_path):
    code = ('import sys\n'
            'from bolt_vib_ros.sim import node as sim_node\n'
            'class Broken(sim_node.BoltSimNode):\n'
            '    def destroy_node(self):\n'
            "        raise RuntimeError('planted error in destroy_node')\n"
            'sys.exit(sim_node.main(node_factory=Broken))\n')
    proc, err = _start_node(tmp_path, 'broken', code=code)
    try:
        time.sleep(0.3)
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=5.0)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = err.read_text()
    assert rc != 0, text
    assert 'RuntimeError: planted error in destroy_node' in text, text


def test_help_prints_usage_and_starts_nothing():
    from bolt_vib_ros.sim.interface import NODE_SPECS
    proc = subprocess.run([sys.executable, '-m', 'bolt_vib_ros.sim.node', '--help'], cwd=REPO,
                          env=_env(PYTHONPATH=REPO), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert 'bolt_sim started' not in proc.stderr
    out = proc.stdout
    for spec in NODE_SPECS:
        assert f'  {spec.name} = ' in out, spec.name
    for topic in ('clamp_force', 'bolt_twist', 'contact_forces', '/diagnostics', '/clock',
                  'base_accel', '~/reset', '~/pause', 'docs/node.md'):
        assert topic in out, topic


def test_make_run_uses_the_domain_it_prints():
    """``make run`` prints its ROS_DOMAIN_ID and runs the node on the same one, in 0-101."""
    env = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    seen = set()
    for _ in range(3):
        proc = subprocess.run(['make', '-s', 'run', 'STAMP=', 'PY=printenv ROS_DOMAIN_ID #'],
                              cwd=REPO, env=env, capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, proc.stderr
        lines = proc.stdout.split('\n')
        printed = int(lines[0].split('ROS_DOMAIN_ID=')[1].split(',')[0])
        used = int(lines[1])
        assert printed == used, proc.stdout
        assert 0 <= used <= 101
        seen.add(used)
    proc = subprocess.run(['make', '-s', 'run', 'STAMP=', 'PY=printenv ROS_DOMAIN_ID #',
                           'ROS_DOMAIN_ID=42'], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=60)
    assert proc.stdout.split('\n')[1] == '42' and 'ROS_DOMAIN_ID=42' in proc.stdout


def test_package_xml_declares_what_the_code_imports():
    """Every third-party module the package imports is a run dependency, every one the
    tests import a run or test dependency, and nothing unused is declared."""
    import ast
    import xml.etree.ElementTree as ET
    tree = ET.parse(os.path.join(REPO, 'package.xml'))
    exec_deps = {e.text for e in tree.findall('exec_depend')}
    test_deps = {e.text for e in tree.findall('test_depend')}
    # module -> rosdep key, written out here
    keys = {'numpy': 'python3-numpy', 'numba': 'python3-numba', 'scipy': 'python3-scipy',
            'matplotlib': 'python3-matplotlib', 'yaml': 'python3-yaml',
            'pytest': 'python3-pytest', 'hypothesis': 'python3-hypothesis',
            'launch': 'launch', 'launch_ros': 'launch_ros', 'aiohttp': 'python3-aiohttp',
            'distributed': 'python3-distributed', 'tqdm': 'python3-tqdm', 'PIL': 'python3-pil',
            'mcap': 'python3-mcap-pip', 'rosbags': 'python3-rosbags-pip',
            'playwright': 'python3-playwright-pip',
            'mcap_ros2': 'python3-mcap-ros2-support-pip'}
    ros = {'rclpy', 'std_srvs', 'geometry_msgs', 'sensor_msgs', 'diagnostic_msgs',
           'rosgraph_msgs', 'rcl_interfaces', 'builtin_interfaces', 'std_msgs'}

    def imported(paths):
        found = set()
        for path in paths:
            with open(path) as fh:
                for node in ast.walk(ast.parse(fh.read())):
                    if isinstance(node, ast.Import):
                        found |= {a.name.split('.')[0] for a in node.names}
                    elif isinstance(node, ast.ImportFrom) and node.level == 0:
                        found.add(node.module.split('.')[0])
        return {keys.get(m, m) for m in found if m in keys or m in ros}

    def py_files(*dirs):
        for d in dirs:
            for root, _, files in os.walk(os.path.join(REPO, d)):
                yield from (os.path.join(root, f) for f in files if f.endswith('.py'))
    run = imported(py_files('bolt_vib_ros', 'launch'))
    tests = imported(py_files('test'))
    assert run <= exec_deps, run - exec_deps
    assert tests <= exec_deps | test_deps, tests - exec_deps - test_deps
    assert exec_deps <= run | {'launch', 'launch_ros'}, exec_deps - run
