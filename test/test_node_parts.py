"""The node's parts without a running node: pacer, /clock grid, launch arguments, coercion."""

import math

import pytest

from bolt_vib_ros.node import launch_args
from bolt_vib_ros.node.outputs import ClockGrid
from bolt_vib_ros.node.pacer import BURST_TICK_PERIOD, TICK_PERIOD, Pacer
from bolt_vib_ros.node.parameter_bridge import check_change, coerce, NODE_SPECS
from bolt_vib_ros.core.parameters import PARAMETERS

DT = 1.0e-6
DECIMATION = 1000          # 1 kHz samples at dt 1 us
QUANTUM = 8


def _burst_sizes(tick_period, rtf, ticks=2000, late=()):
    """Samples per tick of a pacer fed by a fake wall clock ticking every tick_period s
    (ticks in ``late`` come 20 ms late), the step cost of a fast kernel."""
    pacer = Pacer(tick_period, now=0.0)
    pacer.step_cost = 0.1e-6
    sim_time, now, sizes, phase = 0.0, 0.0, [], 0
    for i in range(ticks):
        now += tick_period + (0.02 if i in late else 0.0)
        due = pacer.due(now, sim_time, DT, rtf, QUANTUM)
        sim_time += due.steps * DT
        # samples = decimation boundaries crossed by this chunk
        total = phase + due.steps
        sizes.append(total // DECIMATION)
        phase = total % DECIMATION
    return sizes, sim_time, now


def test_ticks_on_time_publish_at_most_two_samples_per_topic():
    """At 1 kHz and real_time_factor 1 a tick carries at most 2 samples per topic (the
    burst a keep-last-5 subscriber can hold), and the simulation keeps up with the clock."""
    sizes, sim_time, now = _burst_sizes(TICK_PERIOD, 1.0)
    assert max(sizes) <= 2, max(sizes)
    assert abs(sim_time - now) < 3 * TICK_PERIOD
    # The old period: bursts of 10.
    old, _, _ = _burst_sizes(BURST_TICK_PERIOD, 1.0, ticks=400)
    assert max(old) >= 10


def test_a_late_tick_is_caught_up_over_the_following_ticks():
    sizes, sim_time, now = _burst_sizes(TICK_PERIOD, 1.0, late={500, 1200})
    # The 20 ms late tick runs the 22 ms since the previous one plus at most one period...
    assert max(sizes) <= 25, max(sizes)
    # ... and the lag is gone by the end.
    assert abs(sim_time - now) < 3 * TICK_PERIOD


def test_rtf_above_one_bursts_scale_with_the_factor():
    """What docs/node.md states for real_time_factor r: about 2 r samples per tick."""
    for rtf in (2.0, 5.0):
        sizes, sim_time, now = _burst_sizes(TICK_PERIOD, rtf)
        assert max(sizes) <= math.ceil(2 * rtf) + 1, (rtf, max(sizes))
        assert abs(sim_time - rtf * now) < 3 * TICK_PERIOD * rtf


def test_lag_beyond_half_a_second_resyncs():
    pacer = Pacer(TICK_PERIOD, now=0.0)
    due = pacer.due(1.0, 0.0, DT, 1.0, QUANTUM)
    assert due.resynced and pacer.resyncs == 1 and due.steps <= TICK_PERIOD / DT
    # Waiting for input is no resync.
    due = pacer.due(3.0, 0.002, DT, 1.0, QUANTUM, waiting_for_input=True)
    assert not due.resynced and pacer.resyncs == 1


def test_clock_ticks_stay_on_the_grid_over_a_long_run():
    """100 Hz /clock over 2000 s of simulated time in 1.23 ms chunks: every stamp is an
    exact multiple of 10 ms (an accumulated t += 0.01 leaves the grid by tens of ns)."""
    grid = ClockGrid(100.0)
    t, stamps = 0.0, []
    k = 0
    while t < 2000.0:
        k += 1
        t_after = k * 0.0123
        stamps += [grid.stamp_ns(i) for i in grid.ticks(t, t_after)]
        t = t_after
    assert len(stamps) == math.floor(t * 100)
    assert all(s == (i + 1) * 10_000_000 for i, s in enumerate(stamps)), \
        next((i, s) for i, s in enumerate(stamps) if s != (i + 1) * 10_000_000)


def test_clock_grid_at_a_fractional_rate_and_after_a_jump():
    grid = ClockGrid(3.0)
    assert [grid.stamp_ns(k) for k in grid.ticks(0.0, 1.0)] == [333_333_333, 666_666_667,
                                                                  1_000_000_000]
    assert list(grid.ticks(100.0, 100.5)) == [301]     # skips ahead, no burst of 300


def test_numbers_as_text_are_numbers_for_float_parameters():
    dt = PARAMETERS['dt']
    assert coerce(dt, '1e-6') == 1e-6 and coerce(dt, '2e-6') == 2e-6
    assert coerce(dt, '1.0e-6') == 1e-6 and coerce(dt, '+.5e-5') == 5e-6
    for text in ('abc', '1e-6 ', ' 1', 'nan', 'inf', '0x10', '1_0', ''):
        assert coerce(dt, text) == text, text
    assert coerce(PARAMETERS['frame_id'], '12') == '12'       # text stays text
    values = {s.name: s.default for s in NODE_SPECS}
    assert check_change(values, [('dt', coerce(dt, '2e-6'))]) is None
    assert 'must be a number' in check_change(values, [('dt', 'abc')])
    assert 'outside the allowed range' in check_change(values, [('dt', '1e-3')])


def test_use_sim_time_is_refused_with_a_reason():
    values = {s.name: s.default for s in NODE_SPECS}
    assert 'use_sim_time is not supported' in check_change(values, [('use_sim_time', True)])
    assert check_change(values, [('use_sim_time', False)]) is None


def test_launch_arguments_given_win_over_the_file_and_absent_ones_leave_it():
    args = {name: launch_args.UNSET for name, _ in launch_args.MAIN_PARAMETERS}
    assert launch_args.node_parameters('f.yaml', args) == ['f.yaml']
    args['preload'] = '33'
    args['excitation'] = 'topic'
    assert launch_args.node_parameters('f.yaml', args) == [
        'f.yaml', {'preload': 33.0, 'excitation': 'topic'}]
    args['real_time_factor'] = 'fast'
    with pytest.raises(ValueError, match='real_time_factor'):
        launch_args.node_parameters('f.yaml', args)


def test_multi_bolt_launch_has_one_clock_owner():
    args = {'preload': '45.0'}
    nodes = launch_args.multi_bolt_nodes(3, 'f.yaml', args)
    assert [ns for ns, _ in nodes] == ['bolt_1', 'bolt_2', 'bolt_3']
    assert [p[-1]['publish_clock'] for _, p in nodes] == [True, False, False]
    assert all(p[:2] == ['f.yaml', {'preload': 45.0}] for _, p in nodes)
    nodes = launch_args.multi_bolt_nodes(2, 'f.yaml', {}, clock='none')
    assert [p[-1]['publish_clock'] for _, p in nodes] == [False, False]
    with pytest.raises(ValueError):
        launch_args.multi_bolt_nodes(0, 'f.yaml', {})
