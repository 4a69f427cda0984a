"""``study --mcap``: a simulated run written as the node's topics, read back independently.

The file is read with mcap's reader and the mcap_ros2 decoder (which parses the ros2msg
schema text itself), not with the writer; the oracle for the values is the run's own
per-cycle file, written by another path of the study (the cycle statistics of the kernel).
"""

import csv
import json

import pytest

from bolt_vib_ros.study import cli as study


def _cycles(path):
    with open(path) as fh:
        json.loads(fh.readline()[2:])
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]


def test_mcap_of_a_study_run(tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    out = tmp_path / 'out'
    code = study.main(['--preloads', '20', '--cycles', '300', '--no-check-dt',
                       '--no-early-stop', '--workers', '1', '--in-process', '--quiet',
                       '--no-plot', '--mcap', '1000', '--out', str(out)])
    assert code == 0
    files = list((out / 'mcap').glob('*.mcap'))
    assert len(files) == 1
    msgs = {}
    with open(files[0], 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for schema, channel, message, ros in reader.iter_decoded_messages():
            msgs.setdefault(channel.topic, []).append((schema.name, message.log_time, ros))
    assert set(msgs) == {'/clamp_force', '/bolt_twist', '/contact_forces'}
    clamp = msgs['/clamp_force']
    # 300 cycles at 500 Hz = 0.6 s of simulated time at 1000 Hz: samples at 1, 2, ... 600 ms.
    assert len(clamp) == 600
    assert {s for s, _, _ in clamp} == {'geometry_msgs/msg/WrenchStamped'}
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, _, m in clamp]
    assert all(b - a == 1_000_000 for a, b in zip(stamps, stamps[1:]))
    assert [t for _, t, _ in clamp] == stamps          # log time = simulated stamp
    assert len(msgs['/bolt_twist']) == len(msgs['/contact_forces']) == 600
    # Every sample lies within the min/max clamp force of its cycle in the cycle file (a
    # sample on a cycle boundary may be counted in either neighbour).
    cycles = _cycles(next((out / 'cycles').glob('*.csv')))
    assert len(cycles) == 300
    assert stamps[-1] == pytest.approx(cycles[-1]['t_end'] * 1e9, abs=1.0)
    ends = [c['t_end'] for c in cycles]
    for stamp, (_, _, m) in zip(stamps, clamp):
        t = stamp * 1e-9
        k = next(i for i, e in enumerate(ends) if t <= e + 1e-12)
        near = [cycles[j] for j in (k, k + 1) if j < len(cycles)]
        f = m.wrench.force.z
        # The cycle file keeps 9 significant digits (files.format_series): a sample
        # that is its cycle's extreme may lie 5e-9 relative outside the rounded value.
        assert any(c['min_clamp_force'] * (1 - 1e-8) <= f <= c['max_clamp_force'] * (1 + 1e-8)
                   for c in near), (t, f, near)
    # The 20 N joint is shaken hard: the stream moves by more than 0.1 N in 0.6 s.
    forces = [m.wrench.force.z for _, _, m in clamp]
    assert max(forces) - min(forces) > 0.1


def test_mcap_rate_must_be_a_rate(tmp_path, capsys):
    assert study.main(['--preloads', '20', '--mcap', '-5', '--out', str(tmp_path / 'o')]) == 2
    assert '--mcap must be a sample rate' in capsys.readouterr().err
