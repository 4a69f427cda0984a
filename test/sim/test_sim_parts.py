"""The node's parts without a running node: pacer, run, /clock grid, launch plan, table."""

import math

import numpy as np

import pytest
from rclpy.parameter import Parameter

from bolt_vib_ros.ros import launch_plan as launch_args
from bolt_vib_ros.ros.table_node import check_change, coerce, coerce_parameter
from bolt_vib_ros.sim.interface import GUARDS, SPECS, SimSettings
from bolt_vib_ros.sim.loop import FRESH_WINDOW, GRANULARITY, MAX_BATCH, MainLoop, TickSchedule
from bolt_vib_ros.sim.outputs import ClockGrid
from bolt_vib_ros.sim.pacer import RELEASE_MARGIN, TICK_PERIOD, Pacer

PARAMETERS = SPECS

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
        sim_time += due * DT
        steps.append(due)
    return steps, sim_time, now


def test_pacer_keeps_up_and_catches_up_late_ticks_gradually():
    steps, sim_time, now = _run_pacer(1.0, late={300, 700})
    assert abs(sim_time - now) < 2 * TICK_PERIOD
    # The 20 ms late tick runs the 30 ms since the previous one plus at most one period.
    assert max(steps) <= (0.03 + TICK_PERIOD) / DT, max(steps)
    for rtf in (2.0, 5.0):
        steps, sim_time, now = _run_pacer(rtf)
        assert abs(sim_time - rtf * now) < 2 * TICK_PERIOD * rtf


class _FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def _release_thread(rtf=1.0, seconds=2.0, compute=0.003, stall=None, margin=RELEASE_MARGIN,
                    rate=1000.0, granularity=GRANULARITY, change=None):
    """The release thread's loop (``MainLoop.step`` and the sleep to the wake-up it returns)
    on a fake clock. Each tick integrates up to its wall time, takes ``compute`` s of wall
    time and queues its samples at the pacer's release times, as the node does; ``stall`` =
    (from, length) s: the thread is not scheduled then; ``change`` = (at, granularity): the
    release period changes then. Returns per item (sim time, due,
    queued, published, start of its wake-up) and the wall times of the publishing calls."""
    clock = _FakeClock()
    items, calls, wake = [], [], [0.0]
    rel = MainLoop(lambda tag, batch: (calls.append(clock.now), items.extend(
        (t, due, queued, clock.now, wake[0]) for t, due, queued in batch)), clock=clock,
        granularity=granularity)
    pacer = Pacer(TICK_PERIOD, now=0.0)
    pacer.release_margin = margin
    sim = [0.0]

    def tick():
        t_end = rtf * clock.now
        times = np.arange(math.floor(sim[0] * rate + 1e-9) + 1,
                          math.floor(t_end * rate + 1e-9) + 1) / rate
        sim[0] = t_end
        dues = pacer.release_times(times, rtf, clock.now)
        clock.now += compute
        rel.put(dues, [(t, d, clock.now) for t, d in zip(times, dues)])
    rel.set_tick(tick, TICK_PERIOD)
    while clock.now < seconds:
        wake[0] = clock.now
        if change is not None and clock.now >= change[0]:
            rel.granularity = change[1]
        clock.now = max(clock.now, rel.step())
        if stall is not None and stall[0] <= clock.now < stall[0] + stall[1]:
            clock.now = stall[0] + stall[1]
    return np.array(items), np.array(calls)


def test_samples_are_queued_before_due_and_leave_on_time():
    """Each tick's samples are queued before they are due, even when its chunk takes 3 ms
    (a loaded machine; with a release one tick after due, the first sample of a chunk was
    due 1 ms after its tick and was late by the compute time), and leave within one
    GRANULARITY of due: wake-ups carrying samples at most max(GRANULARITY, compute time)
    apart, also across a tick."""
    for compute in (0.001, 0.003):
        items, calls = _release_thread(compute=compute)
        t, due, queued, published, _ = items.T
        assert np.allclose(np.diff(t), 1e-3) and t[-1] > 1.98      # every sample, in order
        assert (due >= queued - 1e-12).all(), (due - queued).min()
        assert (published >= due - 1e-12).all()
        assert (published - due).max() <= GRANULARITY + compute + 1e-9
        assert np.diff(calls).max() <= max(GRANULARITY, compute) + 1e-9, np.diff(calls).max()
        # The latency: one tick plus the margin after the wall time due, plus the wait for
        # the wake-up.
        assert np.allclose(due, t + TICK_PERIOD + RELEASE_MARGIN)


def test_samples_leave_two_or_three_per_wake_up_at_1khz():
    """At 1 kHz and real_time_factor 1 a wake-up publishes 1000 GRANULARITY (2.5) samples per
    topic on average, at most 3 (the old way: a tick's 10 at once), fewer than a
    keep-last-5 subscriber holds."""
    items, calls = _release_thread(compute=0.0015)
    _, counts = np.unique(items[:, 4], return_counts=True)
    mean = 1000 * GRANULARITY
    assert counts.max() <= math.ceil(mean) and 0.9 * mean < counts.mean() <= 1.01 * mean, (
        counts.max(), counts.mean())


def test_release_period_sets_the_wake_ups_and_the_samples_per_wake_up():
    """With a release period of 1 ms (the node's ``release_period``) a wake-up carries one
    sample per topic at 1 kHz and wake-ups come 1 ms apart; 5 ms: 5 samples, 5 ms apart. A
    change while running applies from the next sleep."""
    for period, per_wake in ((0.001, 1.0), (0.005, 5.0)):
        items, _ = _release_thread(compute=0.0005, granularity=period)
        wakes, counts = np.unique(items[:, 4], return_counts=True)
        assert counts.max() <= math.ceil(per_wake) + 1 and abs(
            counts.mean() - per_wake) < 0.1 * per_wake, (period, counts.max(), counts.mean())
        assert np.diff(wakes).min() >= period - 1e-9, (period, np.diff(wakes).min())
        assert np.median(np.diff(wakes)) == pytest.approx(period, rel=0.05)
    items, _ = _release_thread(compute=0.0005, granularity=0.005, change=(1.0, 0.001))
    wakes = np.unique(items[:, 4])
    gaps = np.diff(wakes)
    assert np.median(gaps[wakes[1:] < 1.0]) == pytest.approx(0.005, rel=0.05)
    assert np.median(gaps[wakes[:-1] > 1.01]) == pytest.approx(0.001, rel=0.05)


def test_ticks_add_no_wake_ups_of_their_own():
    """A tick runs at a release wake-up (up to GRANULARITY early): about 1 / GRANULARITY
    wake-ups per second in all."""
    clock = _FakeClock()
    wakes = []
    rel = MainLoop(lambda tag, batch: None, clock=clock)
    pacer = Pacer(TICK_PERIOD, now=0.0)
    ticks = []

    def tick():
        ticks.append(clock.now)
        times = np.arange(len(ticks) * 5, len(ticks) * 5 + 5) * 1e-3
        rel.put(pacer.release_times(times, 1.0, clock.now), list(times))
    rel.set_tick(tick, TICK_PERIOD)
    while clock.now < 2.0:
        wakes.append(clock.now)
        clock.now = max(clock.now, rel.step())
    assert len(wakes) <= 2.0 / GRANULARITY + 2, len(wakes)
    assert abs(len(ticks) - 2.0 / TICK_PERIOD) <= 2


def test_tick_schedule_stays_on_its_grid_and_skips_what_a_stall_missed():
    sched = TickSchedule(0.005, 1.0)
    assert not sched.due(0.999) and sched.due(1.0) and sched.next == 1.005
    assert sched.due(1.0051) and sched.next == pytest.approx(1.010)
    assert sched.due(1.1) and sched.next == pytest.approx(1.105)   # 18 points skipped
    assert not sched.due(1.104)


def test_a_stall_drains_in_bounded_batches():
    """After 100 ms without a wake-up the backlog leaves in batches of at most what came due
    within FRESH_WINDOW plus MAX_BATCH (not all 100 at once); after more than MAX_LATE, at
    once."""
    items, _ = _release_thread(stall=(1.0, 0.1), compute=0.001)   # 100 ms not scheduled
    _, counts = np.unique(items[:, 4], return_counts=True)
    assert counts.max() <= MAX_BATCH + FRESH_WINDOW * 1000 + 1, counts.max()
    late = items[:, 3] - items[:, 1]
    assert late[items[:, 1] > 1.15].max() <= GRANULARITY + 1e-9    # caught up within 50 ms
    items, _ = _release_thread(stall=(1.0, 0.5), compute=0.001)   # longer than MAX_LATE
    _, counts = np.unique(items[:, 4], return_counts=True)
    assert counts.max() > 200                                 # the backlog is not kept
    assert counts.sum() >= 1980


def test_a_slowed_thread_keeps_up():
    """A loaded machine: the thread wakes every 11 ms only. Each wake-up publishes what came
    due since the previous one, so the samples leave at most one wake-up late; with a fixed
    budget of MAX_BATCH per wake-up they fell behind until MAX_LATE (0.27 s late for
    seconds in a trace of the node, scripts/release_trace.py)."""
    published = []
    rel = MainLoop(lambda tag, batch: published.extend((now, d) for d in batch))
    for k in range(300):                    # chunks of 10 samples due 1 ms apart
        rel.put(k * 0.01 + np.arange(1, 11) * 1e-3, list(k * 0.01 + np.arange(1, 11) * 1e-3))
    now = 0.0
    while rel.pending:
        now += 0.011
        rel.release_due(now)
    late = np.array([p - d for p, d in published])
    assert late.max() <= 0.011 + 1e-9, late.max()


def test_rtf_above_one_publishes_about_r_samples_per_millisecond():
    for rtf in (2.0, 4.0):
        items, _ = _release_thread(rtf, compute=0.001)
        _, counts = np.unique(items[:, 4], return_counts=True)
        assert counts.max() <= math.ceil(rtf * 1000 * GRANULARITY) + 1, (rtf, counts.max())


def test_lag_beyond_half_a_second_resyncs():
    pacer = Pacer(TICK_PERIOD, now=0.0)
    steps = pacer.due(1.0, 0.0, DT, 1.0, QUANTUM)
    assert pacer.resyncs == 1 and steps <= TICK_PERIOD / DT
    # Waiting for input is no resync.
    pacer.due(3.0, 0.002, DT, 1.0, QUANTUM, waiting_for_input=True)
    assert pacer.resyncs == 1 and pacer.anchor_wall == 3.0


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
    values = SimSettings()
    assert check_change(values, [('dt', coerce(dt, '2e-6'))]) is None
    assert 'must be a number' in check_change(values, [('dt', 'abc')])
    assert 'outside the allowed range' in check_change(values, [('dt', '1e-3')])


def test_use_sim_time_is_refused_with_a_reason():
    values = SimSettings()
    assert 'use_sim_time is not supported' in check_change(values, [('use_sim_time', True)],
                                                           GUARDS)
    assert check_change(values, [('use_sim_time', False)], GUARDS) is None


def test_launch_arguments_given_win_over_the_file_and_absent_ones_leave_it():
    args = {name: launch_args.UNSET for name, _ in launch_args.MAIN_PARAMETERS}
    assert launch_args.node_parameters('f.yaml', args, SPECS) == ['f.yaml']
    args['preload'] = '33'
    args['excitation'] = 'topic'
    assert launch_args.node_parameters('f.yaml', args, SPECS) == [
        'f.yaml', {'preload': 33.0, 'excitation': 'topic'}]
    args['real_time_factor'] = 'fast'
    with pytest.raises(ValueError, match='real_time_factor'):
        launch_args.node_parameters('f.yaml', args, SPECS)


def test_multi_bolt_launch_has_one_clock_owner():
    args = {'preload': '45.0'}
    nodes = launch_args.multi_bolt_nodes(launch_args.bolt_namespaces(count='3'), 'f.yaml',
                                         args, SPECS)
    assert [ns for ns, _ in nodes] == ['/bolt_1', '/bolt_2', '/bolt_3']
    assert [p[-1]['publish_clock'] for _, p in nodes] == [True, False, False]
    assert all(p[:2] == ['f.yaml', {'preload': 45.0}] for _, p in nodes)
    nodes = launch_args.multi_bolt_nodes(['/a', '/b'], 'f.yaml', {}, SPECS, clock='none')
    assert [p[-1]['publish_clock'] for _, p in nodes] == [False, False]
    with pytest.raises(ValueError, match='count must be a whole number'):
        launch_args.bolt_namespaces(count='0')


def test_one_syntax_names_or_counts_the_bolts():
    names = launch_args.bolt_namespaces
    assert names('bolt_1, rig/bolt_2') == ['/bolt_1', '/rig/bolt_2']
    assert names(count='2') == names('bolt_1,bolt_2') == ['/bolt_1', '/bolt_2']
    assert names() == ['/bolt_1'] and len(names(default_count=2)) == 2
    for kwargs, reason in (({'bolts': 'a', 'count': '2'}, 'not both'),
                           ({'count': 'three'}, "got 'three'"),
                           ({'bolts': ','}, 'at least one namespace')):
        with pytest.raises(ValueError, match=reason):
            names(**kwargs)


def test_encoded_messages_read_back_as_the_samples():
    """The bytes the node publishes, read back by rclpy's own deserializer."""
    from builtin_interfaces.msg import Time
    from rclpy.serialization import deserialize_message
    from bolt_vib_ros.sim.outputs import CHANNELS, Encoder
    for frame in ('bolt', '', 'a/longer_frame_id'):
        for c in CHANNELS:
            enc = Encoder(c, frame)
            for values in ([1.5, -2.25, 3.0e-7][:len(c.columns)],
                           [-0.0, 1e300, 5.0][:len(c.columns)]):
                got = deserialize_message(enc.encode(12, 345678901, values), c.msg_type)
                want = c.build(*values)
                want.header.frame_id, want.header.stamp = frame, Time(sec=12, nanosec=345678901)
                assert got == want, (c.topic, frame, got, want)


def test_a_table_node_takes_any_table_and_rule_across_rows():
    from bolt_vib_ros.core.parameters import ParameterError, ParameterSpec
    from bolt_vib_ros.ros.settings import Settings

    class Toy(Settings):
        specs = (ParameterSpec('gain', 1.0, 'N', 'a gain', 0.0, 10.0),
                 ParameterSpec('mode', 'a', '', 'a mode', choices=('a', 'b')),
                 ParameterSpec('size', 2, '', 'fixed at start', 0, 5, runtime=False))

        def check(self):
            if self.mode == 'b' and self.gain > 5.0:
                raise ParameterError('mode b takes gain up to 5 N')

    guards = {'use_sim_time': lambda v: 'no sim time' if v is True else None}
    toy = Toy()
    assert (toy.gain, toy.mode, toy.size) == (1.0, 'a', 2) and toy == Toy(gain=1.0)
    assert toy.replace(gain=3.0).as_dict() == {'gain': 3.0, 'mode': 'a', 'size': 2}
    with pytest.raises(AttributeError, match='read-only'):
        toy.gain = 2.0
    assert check_change(toy, [('gain', '7')]) is None                   # text as number
    assert check_change(toy, [('gain', 11)]).startswith('gain = 11 is outside')
    assert check_change(toy, [('gain', 7), ('mode', 'b')]) == 'mode b takes gain up to 5 N'
    assert check_change(toy, [('size', 3)]) == 'size is read-only while the node runs'
    assert check_change(toy, [('use_sim_time', True)], guards) == 'no sim time'
    assert check_change(toy, [('other', 1)]) is None                     # not in the table
    assert coerce_parameter(Toy.specs, Parameter('gain', value='4')).value == 4.0
    assert Toy.help_lines()[0] == '  gain = 1.0: [0, 10] N; a gain [N]'
    assert '(read-only while running)' in Toy.help_lines()[2]


def test_run_integrates_what_is_due_and_holds_while_paused():
    from bolt_vib_ros.core import BoltParameters, Simulator
    from bolt_vib_ros.sim.run import Run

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


def test_release_times_are_one_tick_and_the_margin_after_the_wall_time_due():
    pacer = Pacer(TICK_PERIOD, 0.0)
    delay = TICK_PERIOD + RELEASE_MARGIN
    assert np.allclose(pacer.release_times(np.array([0.0, 1.0]), 2.0, 5.0),
                       [delay, 0.5 + delay])
    assert list(pacer.release_times(np.array([0.0, 1.0]), 0.0, 5.0)) == [5.0, 5.0]


def _change(**changed):
    from bolt_vib_ros.sim.run import Change
    old = SimSettings()
    return Change(old, old.replace(**changed), frozenset(changed))


def test_a_parameter_change_says_what_it_does():
    """The effects listed in docs/node.md (Parameters, Effects), parameter by parameter."""
    from bolt_vib_ros.sim.run import EFFECTS

    def effects(c):
        return {e for e in EFFECTS if c.does(e)} | ({f'input {c.input}'} if c.input else set())
    expected = {
        'preload': {'model'}, 'k_t': {'model'}, 'initial_motion': {'model'},
        'dt': {'model', 'decimation'}, 'publish_rate': {'decimation'},
        'real_time_factor': {'reanchor'}, 'diagnostics_rate': {'timers'},
        'status_period': {'timers'}, 'clock_rate': {'clock'}, 'publish_clock': {'clock'},
        'frame_id': set(), 'input_axis': set(), 'input_highpass': set(),
        'release_period': {'release'}}
    changed_to = {'preload': 30.0, 'k_t': 3.0e7, 'initial_motion': 'base', 'dt': 2.0e-6,
                  'publish_rate': 500.0, 'real_time_factor': 2.0, 'diagnostics_rate': 5.0,
                  'status_period': 1.0, 'clock_rate': 50.0, 'publish_clock': False,
                  'frame_id': 'b2', 'input_axis': 'x', 'input_highpass': 1.0,
                  'release_period': 0.001}
    for name, want in expected.items():
        assert effects(_change(**{name: changed_to[name]})) == want, name
    assert effects(_change(excitation='topic')) == {'input start'}
    c = _change(excitation='topic')
    back = type(c)(c.new, c.old, c.names)
    assert effects(back) == {'input stop'}


def test_the_log_line_of_a_change_notes_when_initial_motion_waits():
    from bolt_vib_ros.sim.run import INITIAL_MOTION_NOTE
    c = _change(initial_motion='base', accel_amplitude=500.0)
    assert c.log_line() == ("parameters changed: accel_amplitude 750.0 -> 500.0, "
                            "initial_motion 'rest' -> 'base'" + INITIAL_MOTION_NOTE)
    # It applies at once with a new pre-load, or when the change restarts a diverged run.
    assert not _change(initial_motion='base', preload=30.0).log_line().endswith(')')
    assert c.log_line(diverged=True).endswith("'base'")
    assert _change(frame_id='x').log_line() == "parameters changed: frame_id 'bolt' -> 'x'"


def test_decimation_is_steps_per_published_sample():
    from bolt_vib_ros.sim.run import decimation
    assert decimation(1000.0, 1.0e-6) == 1000
    assert decimation(250.0, 2.0e-6) == 2000
    assert decimation(3000.0, 1.0e-6) == 333              # 333.3 steps, rounded
    assert decimation(100000.0, 1.0e-4) == 1              # faster than the grid: every step


def test_internal_errors_are_counted_and_the_first_is_logged_with_its_traceback():
    from bolt_vib_ros.sim.diagnostics import InternalErrors
    log = []
    errors = InternalErrors(log.append)
    for i in range(3):
        try:
            raise ZeroDivisionError(f'planted {i}')
        except ZeroDivisionError:
            errors.record('the simulation tick')
    assert errors.count == 3 and len(log) == 1
    assert log[0].startswith('internal error in the simulation tick (counted in /diagnostics '
                             'internal_errors; further ones not logged):\nTraceback')
    assert 'ZeroDivisionError: planted 0' in log[0]


def _run(dt=1.0e-6, **params):
    from bolt_vib_ros.core import BoltParameters, Simulator
    from bolt_vib_ros.sim.run import Run
    sim = Simulator(BoltParameters(**params), dt)
    return Run(sim, Pacer(TICK_PERIOD, 0.0), 0.0)


def test_a_diverged_run_reports_one_diverged_tick_and_holds_until_reset():
    run = _run()
    assert not run.tick(0.002, 1.0, 1000).diverged
    run.sim.state[1] += 0.1                               # the bolt 0.1 m off its thread
    tick = run.tick(0.004, 1.0, 1000)
    assert tick.diverged and tick.samples.shape[0] == 0 and run.diverged
    t = run.sim.time
    assert [run.tick(0.004 + 0.002 * i, 1.0, 1000) for i in range(1, 4)] == [None] * 3
    assert run.sim.time == t
    run.reset(0.012, 0.0, 0.0)
    assert not run.diverged and not run.tick(0.014, 1.0, 1000).diverged


def test_a_change_while_diverged_restarts_and_otherwise_moves_with_the_base():
    from bolt_vib_ros.core import BoltParameters
    run = _run()
    run.tick(0.0023, 1.0, 1000)
    sim, t = run.sim, run.sim.time
    z = sim.state[2]
    before = run.base_now()
    # A new amplitude: the base jumps from w_0 sin(omega t) at 750 m/s^2 to 500 m/s^2, and
    # the assembly with it (z by the jump).
    omega = 2 * math.pi * 500.0
    jump = (500.0 - 750.0) / omega ** 2 * math.sin(omega * t)
    c = _change(accel_amplitude=500.0)
    assert not run.apply(c, BoltParameters(accel_amplitude=500.0), 1.0e-6, before, 0.003)
    assert sim.params.accel_amplitude == 500.0 and sim.time == t
    assert sim.state[2] - z == pytest.approx(jump, abs=1e-15) and jump != 0.0
    # A new target factor re-anchors the pacing at the current simulated time.
    c = _change(accel_amplitude=500.0, real_time_factor=2.0)
    run.apply(c, sim.params, 1.0e-6, run.base_now(), 0.004)
    assert (run.pacer.anchor_wall, run.pacer.anchor_sim) == (0.004, t)
    # While diverged, any change restarts from the pre-load.
    sim.state[1] += 0.1
    assert run.tick(0.006, 2.0, 1000).diverged
    assert run.apply(_change(frame_id='b'), sim.params, 1.0e-6, run.base_now(), 0.007)
    assert not run.diverged and run.last_sample is None and run.cycles == 0
    assert not run.tick(0.009, 2.0, 1000).diverged


def _accel_message(stamp_ns, value):
    from geometry_msgs.msg import AccelStamped
    from rclpy.serialization import serialize_message
    msg = AccelStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.accel.linear.z = value
    return serialize_message(msg)


class _Log:
    def warn(self, text, **kwargs):
        pass


def test_input_is_ignored_while_paused_and_a_pause_holds_the_base():
    run = _run()
    run.start_input(SimSettings(), _Log(), 0.0)
    follower = run.input
    for i in range(20):                                   # 2 ms at 10 kHz, from t = 0
        run.take_input(_accel_message(i * 100_000, 1.0), 0, 0.0)
    assert follower.accepted == 20 and follower.live
    run.pause(True, 0.001)
    assert run.paused and not follower.live               # the base is held still
    run.take_input(_accel_message(2_000_000, 1.0), 0, 0.001)
    assert follower.ignored == 1 and follower.accepted == 20
    assert run.tick(0.005, 1.0, 1000) is None
    run.pause(False, 0.5)
    assert not run.paused and (run.pacer.anchor_wall, run.pacer.anchor_sim) == (0.5, 0.0)
    run.take_input(_accel_message(2_100_000, 1.0), 0, 0.5)
    assert follower.accepted == 21


def test_the_status_line_gives_the_factor_achieved_since_the_previous_line():
    run = _run()
    assert run.status_line(0.0, 1.0) == 't 0.000 s: no samples yet; RTF n/a (target 1)'
    tick = run.tick(0.005, 1.0, 1000)
    line = run.status_line(0.010, 1.0)
    assert line.startswith(f't {tick.t_after:.3f} s: F_c ') and line.endswith(
        f'; RTF {tick.t_after / 0.010:.2f} (target 1)'), line
    run.paused = True
    assert run.status_line(0.020, 1.0).endswith('RTF 0.00 (target 1) PAUSED')


def test_diagnostic_status_levels_are_the_message_constants():
    from diagnostic_msgs.msg import DiagnosticStatus
    from bolt_vib_ros.sim import diagnostics
    from bolt_vib_ros.ros.wire import diagnostic_status
    for level, const in ((diagnostics.OK, DiagnosticStatus.OK),
                         (diagnostics.WARN, DiagnosticStatus.WARN),
                         (diagnostics.ERROR, DiagnosticStatus.ERROR), (3, DiagnosticStatus.STALE)):
        s = diagnostic_status(level, 'bolt_sim', 'msg', 'hw', [('a', '1'), ('b', 'x')])
        assert s.level == const
    assert [(kv.key, kv.value) for kv in s.values] == [('a', '1'), ('b', 'x')]
    assert (s.name, s.message, s.hardware_id) == ('bolt_sim', 'msg', 'hw')
