"""``bench node``'s figures (hand-made arrivals) and its ``ideal`` publisher, the floor it
measures sim_node against (issue 9): stamps on the 1 ms grid, at the wall rate."""

import json
import subprocess
import sys

import pytest

from bolt_vib_ros.bench import node as bench_node
from conftest import subprocess_env

MS = 1_000_000      # ns


def test_figures_of_hand_made_arrivals():
    # Stamps 0..9 ms, stamp 4 ms lost, its neighbours 3.0 and 7.5 ms apart in wall time;
    # stamp 6 ms arrives twice (counted once).
    walls = [0.000, 0.001, 0.002, 0.003, 0.0105, 0.0115, 0.0116, 0.0125, 0.0135]
    stamps = [0, 1, 2, 3, 5, 6, 6, 7, 8]
    got = bench_node.figures([(w, s * MS) for w, s in zip(walls, stamps)])
    assert got['expected'] == 9             # 0 .. 8 ms
    assert got['received'] == 8
    assert got['fraction'] == pytest.approx(8 / 9)
    assert got['max_gap_ms'] == pytest.approx(7.5)
    # 8 ms of stamps arrived over 13.5 ms of wall time.
    assert got['achieved_rtf'] == pytest.approx(8.0 / 13.5)


def test_window_starts_after_the_last_listener_joined():
    a = [(1.0, 0), (5.0, 0)]
    b = [(2.0, 0), (4.0, 0)]
    assert bench_node.window([a, b], warmup=0.5, seconds=10.0) == (2.5, 4.0)
    assert bench_node.window([a, b], warmup=0.5, seconds=1.0) == (2.5, 3.5)


def test_ideal_publisher_stamps_one_ms_apart_at_the_wall_rate():
    """Through the bench itself: the ideal way's listener sees stamps 1 ms apart (the
    expected count over the window is its wall length in ms) and receives most of them."""
    out = subprocess.run(
        [sys.executable, '-m', 'bolt_vib_ros.bench', 'node', '--ways', 'ideal', '--seconds',
         '2', '--warmup', '0.5', '--topics', 'clamp_force', '--json'],
        env=subprocess_env(), capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    run = json.loads(out.stdout)['rtf1_ideal']
    assert 'error' not in run, run
    fig = run['clamp_force']
    assert fig['expected'] == pytest.approx(1e3 * fig['wall_s'], rel=0.05)
    assert fig['fraction'] > 0.8
    assert fig['achieved_rtf'] == pytest.approx(1.0, rel=0.05)   # one stamp ms per wall ms
    assert run['tick_period_s'] is None
    assert 0.0 < run['node_cpu_cores'] < 2.0
