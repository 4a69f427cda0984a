"""Recording to MCAP: ``record`` against a running sim_node, and ``write_samples``.

Every file is read back with mcap's reader and mcap-ros2-support's decoder (which parses the
file's own ros2msg schemas), independently of the writer and of its counters.
"""

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import REPO, start, stop, subprocess_env as env, wait_for_text

PERIOD_NS = 1_000_000                    # publish_rate 1000 Hz


@pytest.fixture(scope='module')
def sim_node(tmp_path_factory):
    """sim_node at the defaults (1 kHz, real time) as a process on the test's domain."""
    log = tmp_path_factory.mktemp('sim') / 'sim.log'
    proc = start(['bolt_vib_ros.sim.node'], log, 'bolt_sim started')
    yield proc
    code, _ = stop(proc)
    assert code == 0, open(log).read()


def read_mcap(path):
    """``{topic: [(log_time, publish_time, decoded message, schema name)]}`` and the summary."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    topics = {}
    with open(path, 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        for schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=False):
            assert channel.message_encoding == 'cdr'
            assert schema.encoding == 'ros2msg'
            topics.setdefault(channel.topic, []).append(
                (message.log_time, message.publish_time, decoded, schema.name))
    return header, summary, topics


def read_rosbags(path):
    """``{topic: [(log_time, message)]}`` read by rosbags (its own MCAP reader and CDR
    deserializer, with its Jazzy type store: an implementation independent of mcap's)."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    topics = {}
    with Reader(path) as reader:
        for conn, log_time, raw in reader.messages():
            topics.setdefault(conn.topic, []).append(
                (log_time, store.deserialize_cdr(raw, conn.msgtype)))
    return topics


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def check_complete(rows, what):
    """Stamps strictly increasing and exactly one period apart: nothing lost."""
    stamps = np.array([stamp_ns(m) for _, _, m, _ in rows], dtype=np.int64)
    gaps = np.diff(stamps)
    assert np.all(gaps > 0), f'{what}: stamps not strictly increasing'
    assert np.all(gaps == PERIOD_NS), (
        f'{what}: {int(np.sum(gaps // PERIOD_NS - 1))} samples missing, largest gap '
        f'{gaps.max() / 1e6:.3f} ms')
    return stamps


def test_record_10_s_of_the_node(sim_node, tmp_path):
    out = tmp_path / 'run.mcap'
    log = tmp_path / 'record.log'
    proc = start(['bolt_vib_ros.record', '--output', str(out), '--duration', '10'], log,
                 'recording')
    code, printed = _wait(proc, 30.0)
    assert code == 0, open(log).read()
    header, summary, topics = read_mcap(out)
    assert header.profile == 'ros2'
    assert set(topics) == {'/clamp_force', '/bolt_twist', '/contact_forces', '/diagnostics'}
    clamp = topics['/clamp_force']
    print(f'record printed: {printed.strip()}')
    print('file: ' + ', '.join(f'{t} {len(r)}' for t, r in topics.items()))
    stamps = check_complete(clamp, 'clamp_force')
    # Against the node's own count: at each status it had published samples_published
    # samples, the newest at simulated time published_until; so between two statuses the
    # file must hold exactly the difference of the counts in that span of stamps (a sample
    # at simulated time t is stamped start + t; start from the status's own stamp).
    def published(diag):
        values = {kv.key: kv.value for kv in diag.status[0].values}
        start = stamp_ns(diag) - round(float(values['simulated_time']) * 1e9)
        return (start + round(float(values['published_until']) * 1e9),
                int(values['samples_published']))
    diags = [published(d) for _, _, d, _ in topics['/diagnostics']]
    inside = [(s, n) for s, n in diags if stamps[0] <= s <= stamps[-1]]
    assert len(inside) >= 2, diags
    (s1, n1), (s2, n2) = inside[0], inside[-1]
    half = PERIOD_NS // 2                   # the start's rounding is 1 us, a period 1 ms
    recorded = int(np.sum((stamps > s1 + half) & (stamps <= s2 + half)))
    print(f'clamp_force between two statuses: published {n2 - n1}, recorded {recorded}')
    assert recorded == n2 - n1, (recorded, n2 - n1)
    check_complete(topics['/bolt_twist'], 'bolt_twist')
    check_complete(topics['/contact_forces'], 'contact_forces')
    assert {r[3] for r in clamp} == {'geometry_msgs/msg/WrenchStamped'}
    assert {r[3] for r in topics['/bolt_twist']} == {'sensor_msgs/msg/JointState'}
    assert {r[3] for r in topics['/contact_forces']} == {'geometry_msgs/msg/Vector3Stamped'}
    assert {r[3] for r in topics['/diagnostics']} == {'diagnostic_msgs/msg/DiagnosticArray'}
    for log_time, publish_time, msg, _ in clamp + topics['/bolt_twist']:
        assert 0 < publish_time <= log_time + 10_000_000     # sent before received (+ clock)
    # Values: the 20 N joint tightens toward 25 N (README); the diagnostics' clamp_force is
    # the node's last sample at the status stamp, the same number as in clamp_force.
    force = np.array([m.wrench.force.z for _, _, m, _ in clamp])
    assert np.all((force > 15.0) & (force < 30.0))
    matched = 0
    for _, _, diag, _ in topics['/diagnostics']:
        st = diag.status[0]
        assert st.name == '/bolt_sim'
        values = {kv.key: kv.value for kv in st.values}
        i = int(np.searchsorted(stamps, stamp_ns(diag), side='right')) - 1
        if 0 <= i < stamps.size - 1:         # the node's last sample before the status
            assert float(values['clamp_force']) == pytest.approx(force[i], abs=1e-6)
            matched += 1
    assert matched >= 1
    twist = topics['/bolt_twist'][0][2]
    assert twist.name == ['bolt_twist'] and len(twist.position) == 1
    # The counts the command prints are what the file holds.
    assert f'/clamp_force {len(clamp)}' in printed
    # rosbags, a rosbag2 reader of its own, reads the same messages and values.
    other = read_rosbags(out)
    assert {t: len(r) for t, r in other.items()} == {t: len(r) for t, r in topics.items()}
    assert [m.wrench.force.z for _, m in other['/clamp_force']] == force.tolist()
    assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
            for _, m in other['/clamp_force']] == stamps.tolist()
    assert other['/bolt_twist'][0][1].name == ['bolt_twist']


def _wait(proc, timeout):
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail('record did not stop after --duration')
    return proc.returncode, out


@pytest.mark.parametrize('sigs', [
    (signal.SIGTERM,), (signal.SIGINT,),
    # A terminal's Ctrl-C reaches the whole process group and a launcher may forward a
    # second one: the second lands while the file is being closed.
    (signal.SIGINT, signal.SIGINT), (signal.SIGINT, signal.SIGTERM)],
    ids=['SIGTERM', 'SIGINT', 'SIGINT+SIGINT', 'SIGINT+SIGTERM'])
def test_record_survives_a_signal(sim_node, tmp_path, sigs):
    out = tmp_path / 'cut.mcap'
    log = tmp_path / 'record.log'
    proc = start(['bolt_vib_ros.record', '--output', str(out)], log, 'recording')
    deadline = time.monotonic() + 20.0
    while out.stat().st_size < 200_000 and time.monotonic() < deadline:
        time.sleep(0.1)                      # at least one chunk on disk: mid-recording
    for extra in sigs[1:]:
        proc.send_signal(sigs[0])
        time.sleep(0.02)
        sigs = (extra,)
    sig = sigs[0]
    code, printed = stop(proc, sig)
    text = open(log).read()
    assert code == 0, text
    assert 'Traceback' not in text, text
    header, summary, topics = read_mcap(out)
    assert summary is not None and summary.statistics.message_count == sum(
        len(r) for r in topics.values())
    clamp = topics['/clamp_force']
    assert len(clamp) > 1000
    check_complete(clamp, 'clamp_force after ' + sig.name)
    print(f'{sig.name}: {printed.strip()}')


def test_record_bad_arguments(tmp_path):
    proc = subprocess.run([sys.executable, '-m', 'bolt_vib_ros.record', '--output',
                           str(tmp_path / 'no' / 'such' / 'dir.mcap')], cwd=REPO, env=env(),
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert 'does not exist' in proc.stderr and 'Traceback' not in proc.stderr


# ---------------------------------------------------------------------- write_samples

def test_write_samples_reads_back_as_the_node_topics(tmp_path):
    from bolt_vib_ros.core import SAMPLE, BoltParameters, simulate
    from bolt_vib_ros.record.mcap import write_samples
    params = BoltParameters(preload=30.0)
    samples = simulate(params, cycles=250, sample_rate=2000.0).samples
    path = tmp_path / 'study.mcap'
    counts = write_samples(path, samples, params, namespace='rig/bolt1', start_ns=5 * 10**9)
    header, summary, topics = read_mcap(path)
    assert header.profile == 'ros2'
    n = samples.shape[0]
    assert n == 1000
    assert {t: len(r) for t, r in topics.items()} == {
        '/rig/bolt1/clamp_force': n, '/rig/bolt1/bolt_twist': n, '/rig/bolt1/contact_forces': n}
    assert counts == {t: len(r) for t, r in topics.items()}
    expected_ns = 5 * 10**9 + np.round(samples[:, SAMPLE.t] * 1e9).astype(np.int64)
    for topic, rows in topics.items():
        stamps = np.array([stamp_ns(m) for _, _, m, _ in rows])
        assert np.array_equal(stamps, expected_ns), topic
        assert [r[0] for r in rows] == list(expected_ns)          # log time = sim stamp
        assert all(m.header.frame_id == 'bolt' for _, _, m, _ in rows)
    clamp = [m for _, _, m, _ in topics['/rig/bolt1/clamp_force']]
    assert np.array_equal([m.wrench.force.z for m in clamp], samples[:, SAMPLE.clamp_force])
    assert all(m.wrench.force.x == 0.0 and m.wrench.torque.z == 0.0 for m in clamp)
    twist = [m for _, _, m, _ in topics['/rig/bolt1/bolt_twist']]
    assert all(m.name == ['bolt_twist'] for m in twist)
    np.testing.assert_allclose([m.position[0] for m in twist],
                               samples[:, SAMPLE.x] / 3.17e-3, rtol=1e-15)
    np.testing.assert_allclose([m.velocity[0] for m in twist],
                               samples[:, SAMPLE.x_dot] / 3.17e-3, rtol=1e-15)
    contact = [m.vector for _, _, m, _ in topics['/rig/bolt1/contact_forces']]
    assert np.array_equal([[v.x, v.y, v.z] for v in contact],
                          samples[:, [SAMPLE.thread_normal_force, SAMPLE.head_normal_force,
                                      SAMPLE.base_normal_force]])
    # Physics: the clamp force of a 30 N joint stays near its pre-load over 0.5 s (Table 1:
    # 30 N barely changes), and the base contact carries it.
    assert abs(np.mean(samples[:, SAMPLE.clamp_force]) - 30.0) < 1.0


def test_write_samples_rejects_bad_arrays(tmp_path):
    from bolt_vib_ros.core import SAMPLE, BoltParameters
    from bolt_vib_ros.record.mcap import write_samples
    with pytest.raises(ValueError, match='shape'):
        write_samples(tmp_path / 'a.mcap', np.zeros((3, 2)), BoltParameters())
    rows = np.zeros((3, len(SAMPLE)))
    with pytest.raises(ValueError, match='strictly increasing'):
        write_samples(tmp_path / 'b.mcap', rows, BoltParameters())
