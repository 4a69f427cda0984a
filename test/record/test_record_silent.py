"""``record`` without a publisher (issue 22): a warning names the silent topic after a few
seconds, the summary says it got nothing, and ``--require`` makes that exit 1."""

import subprocess
import sys
import uuid

from conftest import REPO, subprocess_env


def test_record_names_a_topic_without_publisher_and_require_fails(tmp_path):
    namespace = 'nobody_' + uuid.uuid4().hex[:8]          # no bolt publishes here
    topic = f'/{namespace}/clamp_force'
    out = tmp_path / 'run.mcap'
    proc = subprocess.run(
        [sys.executable, '-m', 'bolt_vib_ros.record', '--output', str(out), '--duration',
         '4', '--namespace', namespace, '--topics', 'clamp_force', '--require'],
        cwd=REPO, env=subprocess_env(), capture_output=True, text=True, timeout=90)
    text = proc.stdout + proc.stderr
    assert 'Traceback' not in text and proc.returncode not in (134, -6), text[-2000:]
    assert proc.returncode == 1, text[-2000:]
    assert f'no publisher of {topic}' in proc.stderr, text[-2000:]
    assert f'nothing received on {topic}' in proc.stdout, text[-2000:]
    assert out.stat().st_size > 0                          # still a closed, valid file


def test_record_refuses_a_bad_topic_name_before_starting(tmp_path):
    out = tmp_path / 'run.mcap'
    proc = subprocess.run(
        [sys.executable, '-m', 'bolt_vib_ros.record', '--output', str(out), '--namespace',
         'bad ns', '--duration', '1'],
        cwd=REPO, env=subprocess_env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert '--namespace' in proc.stderr and "'/bad ns/clamp_force'" in proc.stderr
    assert 'Traceback' not in proc.stderr
    assert not out.exists()                                # refused before anything started
