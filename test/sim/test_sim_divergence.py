"""sim_node divergence: ERROR, no garbage published, recovery by parameter change or ~/reset."""

from node_harness import Harness, stamp_ns, values

ERROR = b'\x02'


def _is_error(status):
    return status.level == ERROR and 'diverged' in status.message


def test_divergence_error_and_recovery(ros_context):
    from std_srvs.srv import Trigger
    h = Harness(ros_context, {'publish_rate': 200.0, 'diagnostics_rate': 5.0,
                              'publish_clock': False})
    try:
        node = h.node
        reset = h.probe.create_client(Trigger, '/bolt_sim/reset')
        assert h.spin_until(lambda: len(h.clamp) > 10, 30.0)

        # 20000 m/s^2 at 50 Hz (w_0 = 0.2 m) throws the component off within 0.2 ms.
        result = h.set_params(accel_amplitude=20000.0, frequency=50.0)
        assert result.successful, result.reason
        status = h.wait_status(_is_error, 30.0)
        assert status is not None and values(status)['diverged'] == 'True'
        assert node.diverged
        # Nothing published past the divergence: no stamp after the simulated time it
        # stopped at (what was queued before may still arrive late on a loaded machine).
        t = node.sim.time
        h.spin_for(0.3)
        assert node.sim.time == t
        last_ns = node.start_stamp_ns + round(t * 1e9)
        assert all(stamp_ns(m.header.stamp) <= last_ns for m in h.clamp)
        assert all(abs(m.wrench.force.z) < 1e4 for m in h.clamp)
        n = len(h.clamp)

        # ~/reset with the same parameters restarts, and diverges again: still ERROR.
        res = h.call(reset, Trigger.Request())
        assert res.success
        assert h.wait_status(_is_error, 30.0) is not None

        # While diverged, any change restarts the run, so initial_motion applies at once:
        # its log line must not say that it waits for the next ~/reset.
        lines = []
        logger = node.get_logger()

        class Capture:
            def __getattr__(self, name):
                return getattr(logger, name)

            def info(self, msg, **kw):
                lines.append(msg)
                return logger.info(msg, **kw)

        node.get_logger = Capture
        result = h.set_params(initial_motion='base')
        del node.get_logger
        assert result.successful, result.reason
        (line,) = [m for m in lines if 'initial_motion' in m]
        assert "'rest' -> 'base'" in line and 'next ~/reset' not in line, line
        assert h.wait_status(_is_error, 30.0) is not None    # restarted, diverges again

        # A parameter change recovers.
        result = h.set_params(accel_amplitude=750.0, frequency=500.0, initial_motion='rest')
        assert result.successful, result.reason
        assert not node.diverged
        assert h.spin_until(lambda: len(h.clamp) > n + 10, 30.0)
        status = h.wait_status(lambda s: s.level != ERROR, 30.0)
        assert status is not None and values(status)['diverged'] == 'False'

        # A non-physical state (the bolt 0.1 m off its thread) diverges at once; ~/reset
        # recovers with the current parameters.
        with node._lock:        # not while a tick's kernel runs (it writes the state back)
            node.sim.state[1] += 0.1
        assert h.wait_status(_is_error, 30.0) is not None
        n = len(h.clamp)
        res = h.call(reset, Trigger.Request())
        assert res.success and not node.diverged
        assert h.spin_until(lambda: len(h.clamp) > n + 10, 30.0)
        assert all(abs(m.wrench.force.z - 20.0) < 5.0 for m in h.clamp[n:])
        assert h.wait_status(lambda s: s.level != ERROR, 30.0) is not None
    finally:
        h.close()
