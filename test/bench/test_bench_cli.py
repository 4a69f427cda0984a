"""``bench`` refuses bad arguments before it starts anything (issue 22): for every command a
subprocess with a bad option exits 2 with the option and its allowed range, no traceback and
no core dump; and an error after rclpy started ends as a Python error, not a C++ terminate."""

import argparse
import subprocess
import sys

import pytest

from bolt_vib_ros.bench._proc import COUNT, POSITIVE, number
from conftest import REPO, subprocess_env

#: ``python -m`` arguments of each command.
COMMANDS = {'kernel': ['bolt_vib_ros.bench'], 'node': ['bolt_vib_ros.bench', 'node'],
            'monitor': ['bolt_vib_ros.bench', 'monitor'],
            'dashboard': ['bolt_vib_ros.bench', 'dashboard'],
            'soak': ['bolt_vib_ros.bench', 'soak']}


def run(args, timeout=60):
    """``python -m args`` with the test's loopback environment: (exit code, stderr)."""
    proc = subprocess.run([sys.executable, '-m'] + args, cwd=REPO, env=subprocess_env(),
                          capture_output=True, text=True, timeout=timeout)
    return proc.returncode, proc.stderr


def refused(args, *words):
    """Assert that ``args`` exit 2 naming each of ``words``, without traceback or abort."""
    code, err = run(args)
    assert code not in (134, -6) and 'terminate called' not in err, err[-2000:]
    assert 'Traceback' not in err, err[-2000:]
    assert code == 2, err[-2000:]
    for word in words:
        assert word in err, err[-2000:]


@pytest.mark.parametrize('command, bad, words', [
    ('kernel', ['--repeats', '0'], ['--repeats', 'must be >= 1']),
    ('kernel', ['--smoke', '--cycles', 'many'], ['--cycles', "'many' is not a number"]),
    ('node', ['--seconds', '-5'], ['--seconds', 'must be > 0']),
    ('node', ['--rtf', '1', '2000'], ['--rtf', 'must be in [0, 1000]']),
    ('monitor', ['--rate', '0'], ['--rate', 'must be > 0']),
    ('dashboard', ['--port', '70000'], ['--port', 'must be in [0, 65535]']),
    ('soak', ['--quick', '--warmup', 'nan'], ['--warmup', 'must be >= 0']),
])
def test_bad_option_is_refused_before_anything_starts(command, bad, words):
    refused(COMMANDS[command] + bad, *words)


def test_soak_refuses_a_log_dir_it_cannot_create(tmp_path):
    blocker = tmp_path / 'a_file'
    blocker.write_text('')
    refused(COMMANDS['soak'] + ['--quick', '--log-dir', str(blocker / 'x')], '--log-dir',
            'cannot create', str(blocker / 'x'))


def test_unknown_command_is_refused():
    refused(['bolt_vib_ros.bench', 'kernal'], "unknown command 'kernal'", 'soak')


def test_an_error_after_rclpy_started_is_a_python_error():
    code = ('from bolt_vib_ros.bench._proc import Session\n'
            'with Session() as s:\n'
            '    s.node("bench_error_probe")\n'
            '    s.spin_in_thread()\n'
            '    raise RuntimeError("on purpose")\n')
    proc = subprocess.run([sys.executable, '-c', code], cwd=REPO, env=subprocess_env(),
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert 'RuntimeError: on purpose' in proc.stderr
    assert 'terminate called' not in proc.stderr


def test_number_types_name_the_range():
    assert COUNT('3') == 3 and POSITIVE('0.5') == 0.5
    assert number(float, 0.0, 1.0)('1') == 1.0
    for parse, text, why in ((COUNT, '0', 'must be >= 1'), (COUNT, '1.5', 'not a number'),
                             (POSITIVE, '0', 'must be > 0'), (POSITIVE, 'inf', None),
                             (number(float, 0.0, 1.0), '1.01', 'in [0, 1]'),
                             (number(float, 0.0, 1.0), 'nan', 'in [0, 1]')):
        if why is None:
            assert parse(text) == float('inf')      # no upper bound given
            continue
        with pytest.raises(argparse.ArgumentTypeError, match=why.replace('[', r'\[')):
            parse(text)
