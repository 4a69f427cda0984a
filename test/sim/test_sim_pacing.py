"""sim_node pacing: real time at real_time_factor 1, faster when as fast as possible."""

import time

import pytest

from node_harness import Harness, values


def _rate(h, seconds):
    """Simulated seconds per wall second over ``seconds`` of spinning, and the share of one
    core (CPU s per wall s) this process got meanwhile (small on a loaded machine)."""
    sim = h.node.sim
    t0, w0, c0 = sim.time, time.monotonic(), time.process_time()
    h.spin_for(seconds)
    wall = time.monotonic() - w0
    return (sim.time - t0) / wall, (time.process_time() - c0) / wall


def _paced_rate(h, seconds, every=0.1):
    """Simulated s per wall s over ``seconds``, from how far the node is ahead of the wall
    clock (:func:`_ahead`, whose slope is the rate minus 1): the best point of the first and
    of the last third of the points (at least 6), so a momentary lag at one end (the GIL held
    by this process's subscribers, one slow tick) is not read as a rate, while a node slower
    than real time loses ``1 - rate`` s per s at every point. Also the share of one core this
    process got."""
    points, c0, w0 = [], time.process_time(), time.monotonic()
    while time.monotonic() - w0 < seconds or len(points) < 6:
        h.spin_for(every)
        points.append((time.monotonic() - w0, _ahead(h.node)))
    cpu = (time.process_time() - c0) / (time.monotonic() - w0)
    third = len(points) // 3                # about the first and the last second
    first = max(points[:third], key=lambda p: p[1])
    last = max(points[-third:], key=lambda p: p[1])
    return 1.0 + (last[1] - first[1]) / (last[0] - first[0]), cpu


def _ahead(node):
    """How far (s) the simulated time is ahead of the wall clock since the pacer's anchor."""
    with node._lock:
        pacer = node.pacer
        return node.sim.time - pacer.anchor_sim - (time.perf_counter() - pacer.anchor_wall)


def test_real_time_factor_one(ros_context):
    """Never ahead of real time; behind it only if a status says so (a loaded machine may
    not give the node the CPU for real time: that is reported, not hidden). Ahead is
    measured against the wall clock since the pacer's anchor: over a window of a few
    seconds a node that fell behind during start-up may rightly run faster to catch up."""
    h = Harness(ros_context, {'diagnostics_rate': 1.0, 'publish_rate': 1000.0})
    try:
        h.spin_for(0.3)                       # past start-up
        n0 = len(h.diag)
        most_ahead = -1.0
        for _ in range(30):
            h.spin_for(0.1)
            most_ahead = max(most_ahead, _ahead(h.node))
        rate, cpu = _paced_rate(h, 3.0)
        behind = any('behind real time' in m.status[0].message for m in h.diag[n0:])
        print(f'\n  {rate:.3f} simulated s per wall s with {cpu:.2f} of a core, at most '
              f'{most_ahead * 1e3:.1f} ms ahead')
        # A tick computes up to one tick period and the release margin ahead (sim/pacer.py).
        assert most_ahead < 0.05, most_ahead
        assert rate > 0.96 or behind, (rate, cpu)
        status = h.last_status()
        v = values(status)
        achieved = float(v['real_time_factor'])
        # One window may run faster while the pacer catches up a lag of a loaded machine;
        # that it never gets ahead overall is the 3 s rate above.
        assert achieved > 0.95 or 'behind real time' in status.message, status.message
        # dt = 1 us: steps per wall second are the factor achieved times 1e6.
        assert float(v['steps_per_second']) == pytest.approx(achieved * 1e6, rel=1e-3)
    finally:
        h.close()


def test_as_fast_as_possible_beats_real_time(ros_context):
    """At rtf 0 nothing waits for the wall clock: faster than real time whenever the
    process gets most of a core (the speed itself is the bench's, docs/speed.md)."""
    h = Harness(ros_context, {'real_time_factor': 0.0, 'publish_rate': 100.0,
                              'diagnostics_rate': 2.0})
    try:
        h.spin_for(0.3)
        rate, cpu = _rate(h, 2.0)
        print(f'\n  {rate:.3f} simulated s per wall s with {cpu:.2f} of a core')
        # Unpaced, the main loop runs chunk after chunk (FAST_CHUNK_WALL > TICK_PERIOD):
        # given half a core it beats real time; starved by other processes it may not.
        assert rate > 1.1 or cpu < 0.5, (rate, cpu)
        v = values(h.last_status())
        assert v['real_time_factor_target'] == '0'
        assert 'behind real time' not in h.last_status().message
        # Services still answer between chunks.
        from std_srvs.srv import SetBool
        res = h.call(h.probe.create_client(SetBool, '/bolt_sim/pause'), SetBool.Request(
            data=True), timeout=30.0)
        assert res.success
    finally:
        h.close()


def test_falling_behind_is_reported(ros_context):
    h = Harness(ros_context, {'real_time_factor': 200.0, 'publish_rate': 10.0,
                              'diagnostics_rate': 2.0})
    try:
        status = h.wait_status(lambda s: float(values(s)['simulated_time']) > 0.2, 6.0)
        v = values(status)
        assert status.level == b'\x01' and 'behind real time' in status.message
        assert float(v['real_time_factor']) < 190.0
    finally:
        h.close()
