"""sim_node pacing: real time at real_time_factor 1, faster when as fast as possible."""

import time

from node_harness import Harness, values


def _rate(h, seconds):
    """Simulated seconds per wall second over ``seconds`` of spinning."""
    sim = h.node.sim
    t0, w0 = sim.time, time.monotonic()
    h.spin_for(seconds)
    return (sim.time - t0) / (time.monotonic() - w0)


def test_real_time_factor_one(ros_context):
    h = Harness(ros_context, {'diagnostics_rate': 1.0, 'publish_rate': 1000.0})
    try:
        h.spin_for(0.3)                       # past start-up
        rate = _rate(h, 3.0)
        assert abs(rate - 1.0) < 0.04, rate
        status = h.last_status()
        v = values(status)
        assert abs(float(v['real_time_factor']) - 1.0) < 0.05, v['real_time_factor']
        assert abs(float(v['steps_per_second']) - 1.0e6) < 5.0e4
        assert 'behind real time' not in status.message
    finally:
        h.close()


def test_as_fast_as_possible_beats_real_time(ros_context):
    h = Harness(ros_context, {'real_time_factor': 0.0, 'publish_rate': 100.0,
                              'diagnostics_rate': 2.0})
    try:
        h.spin_for(0.3)
        rate = _rate(h, 2.0)
        assert rate > 1.1, rate
        v = values(h.last_status())
        # Chunks stay short (bounded in steps by the pacer: test_node_parts), so services
        # still answer between chunks; wall-time figures belong to the bench, not here.
        assert v['real_time_factor_target'] == '0'
        # Services still answer between chunks.
        from std_srvs.srv import SetBool
        res = h.call(h.probe.create_client(SetBool, '/bolt_sim/pause'), SetBool.Request(
            data=True), timeout=2.0)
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
