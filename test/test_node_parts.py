"""The node's parts without a running node: pacer, run, /clock grid, launch arguments, bridge."""

import math

import numpy as np

import pytest
from rclpy.parameter import Parameter

from bolt_vib_ros.node import launch_args
from bolt_vib_ros.node.outputs import ClockGrid
from bolt_vib_ros.node.pacer import TICK_PERIOD, Pacer
from bolt_vib_ros.node.releaser import GRANULARITY, MAX_BATCH, Releaser
from bolt_vib_ros.node.parameter_bridge import coerce
from bolt_vib_ros.core.parameters import PARAMETERS
from bolt_vib_ros.sim_node import BRIDGE, NODE_SPECS

check_change = BRIDGE.check_change

DT = 1.0e-6
QUANTUM = 8


def _run_pacer(rtf, ticks=1000, late=()):
    """Steps per tick of a pacer fed by a fake wall clock ticking every TICK_PERIOD s (ticks
    in ``late`` come 20 ms late), with the step cost of a fast kernel."""
    pacer = Pacer(TICK_PERIOD, now=0.0)
    pacer.step_cost = 0.1e-6
    sim_time, now, steps = 0.0, 0.0, []
    for i in range(ticks):
        now += TICK_PERIOD + (0.02 if i in late else 0.0)
        due = pacer.due(now, sim_time, DT, rtf, QUANTUM)
        sim_time += due.steps * DT
        steps.append(due.steps)
    return steps, sim_time, now


def test_pacer_keeps_up_and_catches_up_late_ticks_gradually():
    steps, sim_time, now = _run_pacer(1.0, late={300, 700})
    assert abs(sim_time - now) < 2 * TICK_PERIOD
    # The 20 ms late tick runs the 30 ms since the previous one plus at most one period.
    assert max(steps) <= (0.03 + TICK_PERIOD) / DT, max(steps)
    for rtf in (2.0, 5.0):
        steps, sim_time, now = _run_pacer(rtf)
        assert abs(sim_time - rtf * now) < 2 * TICK_PERIOD * rtf


def _node_like_release(rtf=1.0, seconds=2.0, stall=None, spread=True):
    """Chunks of 10 ms (10 samples at 1 kHz, rtf 1) queued as the node queues them, and the
    release thread's wake-ups simulated every GRANULARITY s (a stall: no wake-up for
    ``stall`` = (from, length) s). Returns the sizes of the published batches."""
    batches = []
    rel = Releaser(lambda tag, items: batches.append(len(items)), start=False)
    pacer = Pacer(TICK_PERIOD, now=0.0)
    sim_time, now, next_tick = 0.0, 0.0, TICK_PERIOD
    rate = 1000.0
    while now < seconds:
        now = round(now + GRANULARITY / 4, 9)
        if now >= next_tick:                       # a tick: integrate up to now
            t_end = rtf * now
            times = np.arange(math.floor(sim_time * rate) + 1,
                              math.floor(t_end * rate + 1e-9) + 1) / rate
            if spread:
                rel.put(pacer.wall_of(times, rtf) + TICK_PERIOD, list(times))
            elif times.size:
                batches.append(times.size)         # the old way: all at once
            sim_time = t_end
            next_tick += TICK_PERIOD
        stalled = stall is not None and stall[0] <= now < stall[0] + stall[1]
        if not stalled and round(now / GRANULARITY, 6) % 1 == 0:
            rel.release_due(now)
    return batches


def test_samples_leave_one_wake_up_at_a_time():
    """At 1 kHz and real_time_factor 1 a wake-up publishes 2 samples per topic, at most 3 (the
    old way: the tick's 10 at once), fewer than a keep-last-5 subscriber holds."""
    spread = _node_like_release()
    assert max(spread) <= 3 and sum(spread) >= 1980, (max(spread), sum(spread))
    assert 1.8 < sum(spread) / len(spread) <= 2.01
    old = _node_like_release(spread=False)
    assert max(old) == 10


def test_a_stall_drains_in_bounded_batches():
    batches = _node_like_release(stall=(1.0, 0.1))            # 100 ms not scheduled
    assert max(batches) <= MAX_BATCH
    batches = _node_like_release(stall=(1.0, 0.5))            # longer than MAX_LATE
    assert max(batches) > MAX_BATCH                           # the backlog is not kept
    assert sum(batches) >= 1980


def test_rtf_above_one_publishes_about_r_samples_per_millisecond():
    for rtf in (2.0, 4.0):
        batches = _node_like_release(rtf)
        assert max(batches) <= math.ceil(rtf * 1000 * GRANULARITY) + 1, (rtf, max(batches))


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
    stamps = [grid.stamp_ns(k) for k in grid.ticks(0.0, 1.0)]
    assert stamps == [333_333_333, 666_666_667, 1_000_000_000]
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


def test_encoded_messages_read_back_as_the_samples():
    """The bytes the node publishes, read back by rclpy's own deserializer."""
    from rclpy.serialization import deserialize_message
    from bolt_vib_ros.node.outputs import CHANNELS, Encoder
    for frame in ('bolt', '', 'a/longer_frame_id'):
        for c in CHANNELS:
            enc = Encoder(c, frame)
            for values in ([1.5, -2.25, 3.0e-7][:len(c.columns)],
                           [-0.0, 1e300, 5.0][:len(c.columns)]):
                got = deserialize_message(enc.encode(12, 345678901, values), c.msg_type)
                want = enc.message(12, 345678901, values)
                assert got == want, (c.topic, frame, got, want)


def test_the_bridge_takes_any_table_and_whole_set_validator():
    from bolt_vib_ros.core.parameters import ParameterError, ParameterSpec
    from bolt_vib_ros.node.parameter_bridge import ParameterBridge

    def whole(values):
        if values['mode'] == 'b' and values['gain'] > 5.0:
            raise ParameterError('mode b takes gain up to 5 N')
        return values['gain'] * 2

    specs = (ParameterSpec('gain', 1.0, 'N', 'a gain', 0.0, 10.0),
             ParameterSpec('mode', 'a', '', 'a mode', choices=('a', 'b')),
             ParameterSpec('size', 2, '', 'fixed at start', 0, 5, runtime=False))
    bridge = ParameterBridge(specs, whole, guards={
        'use_sim_time': lambda v: 'no sim time' if v is True else None})
    values = {'gain': 1.0, 'mode': 'a', 'size': 2}
    assert bridge.validate(values) == 2.0
    assert bridge.check_change(values, [('gain', '7')]) is None          # text as number
    assert bridge.check_change(values, [('gain', 11)]).startswith('gain = 11 is outside')
    assert bridge.check_change(values, [('gain', 7), ('mode', 'b')]) == \
        'mode b takes gain up to 5 N'
    assert bridge.check_change(values, [('size', 3)]) == 'size is read-only while the node runs'
    assert bridge.check_change(values, [('use_sim_time', True)]) == 'no sim time'
    assert bridge.check_change(values, [('other', 1)]) is None           # not in the table
    assert bridge.changed_values(values, [Parameter('gain', value=3)]) == (
        {'gain': 3.0, 'mode': 'a', 'size': 2}, {'gain'})
    assert bridge.pre_set([Parameter('gain', value='4')])[0].value == 4.0
    assert bridge.help_lines()[0] == '  gain = 1.0: [0, 10] N; a gain [N]'
    assert '(read-only while running)' in bridge.help_lines()[2]


def test_run_integrates_what_is_due_and_holds_while_paused():
    from bolt_vib_ros.core import BoltParameters, Simulator
    from bolt_vib_ros.node.run import Run

    sim = Simulator(BoltParameters(), 1.0e-6)
    run = Run(sim, Pacer(TICK_PERIOD, 0.0), 0.0)
    # 5 ms of wall time at real_time_factor 1: 5000 steps of 1 us are due (below the cap of
    # the elapsed wall time plus one tick, 15000), rounded down to the step quantum.
    tick = run.tick(0.005, 1.0, 1000)
    expected = 5000 - 5000 % sim.step_quantum
    assert tick.steps == expected and not tick.diverged
    assert math.isclose(tick.t_after - tick.t_before, expected * 1.0e-6, rel_tol=1e-12)
    assert tick.samples.shape[0] == expected // 1000 and run.window.steps == expected
    run.paused = True
    assert run.tick(0.010, 1.0, 1000) is None and run.window.paused
    assert sim.time == tick.t_after                      # nothing ran while paused


def test_release_times_are_one_tick_after_the_wall_time_due():
    pacer = Pacer(TICK_PERIOD, 0.0)
    assert np.allclose(pacer.release_times(np.array([0.0, 1.0]), 2.0, 5.0),
                       [TICK_PERIOD, 0.5 + TICK_PERIOD])
    assert list(pacer.release_times(np.array([0.0, 1.0]), 0.0, 5.0)) == [5.0, 5.0]
