"""Two namespaced bolts, a monitor per bolt and a dashboard, in one rclpy executor.

``/bolt_1/bolt_sim`` is pre-loaded to 45 N and ``/bolt_2/bolt_sim`` to 20 N, both without
excitation (``accel_amplitude`` 0: the clamp force stays at the pre-load, eq 9 of the
paper at rest), so a clamp force near 45 N can only come from bolt_1 and one near 20 N
only from bolt_2. On ``/diagnostics`` every status must be told apart by its name (the
fully qualified node name), each monitor must report its own bolt's clamp force, and the
dashboard of namespace ``bolt_2`` must keep bolt_2's status and monitor while bolt_1 goes
on publishing after bolt_2 stopped.
"""

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from conftest import spin_until

from diagnostic_msgs.msg import DiagnosticArray

PRELOADS = {'bolt_1': 45.0, 'bolt_2': 20.0}


def _values(status):
    return {kv.key: kv.value for kv in status.values}


def test_two_namespaced_bolts_are_told_apart(ros_context):
    from bolt_vib_ros.dashboard.node import DashboardNode
    from bolt_vib_ros.monitor.node import BoltMonitorNode
    from bolt_vib_ros.sim.node import BoltSimNode
    ctx = ros_context
    sims = {ns: BoltSimNode('bolt_sim', namespace=ns, context=ctx, parameter_overrides=[
        Parameter('preload', value=p), Parameter('accel_amplitude', value=0.0),
        Parameter('diagnostics_rate', value=10.0), Parameter('publish_clock', value=False),
        Parameter('status_period', value=0.0)]) for ns, p in PRELOADS.items()}
    monitors = {ns: BoltMonitorNode(namespace=ns, context=ctx, parameter_overrides=[
        Parameter('window', value=0.2), Parameter('settle_time', value=0.0),
        Parameter('diagnostics_rate', value=10.0)]) for ns in PRELOADS}
    dash = DashboardNode(context=ctx, parameter_overrides=[
        Parameter('namespace', value='bolt_2'), Parameter('stale_after', value=60.0)])
    probe = rclpy.create_node('probe', context=ctx)
    seen = []                                   # every status on /diagnostics, in order
    probe.create_subscription(DiagnosticArray, '/diagnostics',
                              lambda msg: seen.extend(msg.status), 100)
    executor = SingleThreadedExecutor(context=ctx)
    nodes = [*sims.values(), *monitors.values(), dash, probe]
    for node in nodes:
        executor.add_node(node)
    bolt_names = {ns: f'/{ns}/bolt_sim' for ns in PRELOADS}
    monitor_names = {ns: f'/{ns}/bolt_monitor: /{ns}/clamp_force' for ns in PRELOADS}

    def named(name):
        return [st for st in seen if st.name == name]

    def monitor_means(name):
        return [_values(st)['mean_clamp_force_N'] for st in named(name)
                if 'mean_clamp_force_N' in _values(st)]

    try:
        names = [*bolt_names.values(), *monitor_names.values()]
        got = spin_until(executor, lambda: all(named(n) for n in bolt_names.values())
                         and all(monitor_means(n) for n in monitor_names.values()), 60.0)
        assert got, sorted({st.name for st in seen})
        # Each status is told apart by name: one name per node, the hardware_id kept.
        assert {st.name for st in seen} == set(names)
        for ns, name in bolt_names.items():
            assert {st.hardware_id for st in named(name)} == {'bolt_vib_ros/bolt'}
            assert {_values(st)['preload'] for st in named(name)} == {f'{PRELOADS[ns]:g}'}
        # Each monitor follows its own bolt.
        for ns, name in monitor_names.items():
            assert {st.hardware_id for st in named(name)} == {f'/{ns}/clamp_force'}
            mean = float(monitor_means(name)[-1])
            print(f'\n  {name}: mean {mean:g} N')
            assert mean == pytest.approx(PRELOADS[ns], abs=0.5)
        # bolt_2 stops; bolt_1 and its monitor go on: the dashboard of bolt_2 keeps bolt_2.
        executor.remove_node(sims['bolt_2'])
        sims['bolt_2'].destroy_node()
        nodes.remove(sims['bolt_2'])
        n = len(named(bolt_names['bolt_1']))
        assert spin_until(executor, lambda: len(named(bolt_names['bolt_1'])) >= n + 3, 30.0)
        snap = dash.snapshot(100)
        print(f"  dashboard of bolt_2: {snap['status']['name']}, monitors "
              f"{[m['name'] for m in snap['monitors']]}")
        assert snap['bolt'] == bolt_names['bolt_2']
        assert snap['status']['name'] == bolt_names['bolt_2']
        assert snap['status']['values']['preload'] == '20'
        assert [m['name'] for m in snap['monitors']] == [monitor_names['bolt_2']]
    finally:
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
