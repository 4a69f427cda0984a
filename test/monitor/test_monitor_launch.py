"""The monitored launch: the namespacing plan, the launch file, and two bolts in one process."""

import os
import py_compile

import pytest

from conftest import spin_until

from bolt_vib_ros.ros.launch_plan import bolt_namespaces, monitored_bolts

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LAUNCH = os.path.join(REPO, 'launch', 'monitored.launch.py')


def test_plan_namespaces_and_values():
    plan = monitored_bolts(bolt_namespaces('bolt_1, bolt_2,rig/bolt_3'), preloads='45,20,30',
                           accel_amplitudes='100', real_time_factor='0')
    assert [b['namespace'] for b in plan] == ['/bolt_1', '/bolt_2', '/rig/bolt_3']
    assert [b['sim']['preload'] for b in plan] == [45.0, 20.0, 30.0]
    assert all(b['sim']['accel_amplitude'] == 100.0 for b in plan)
    assert all(b['sim']['real_time_factor'] == 0.0 for b in plan)
    assert monitored_bolts(bolt_namespaces()) == [
        {'namespace': '/bolt_1', 'sim': {}, 'monitor': {}}]
    assert [b['namespace'] for b in monitored_bolts(bolt_namespaces(count='2'))] == [
        '/bolt_1', '/bolt_2']


@pytest.mark.parametrize('kwargs, reason', [
    ({'bolts': ','}, 'at least one namespace'),
    ({'bolts': '1bolt'}, 'not a valid ROS namespace'),
    ({'bolts': 'bolt-1'}, 'not a valid ROS namespace'),
    ({'bolts': 'a,a'}, 'given twice'),
    ({'bolts': 'a,b,c', 'preloads': '1,2'}, 'preloads has 2 values for 3 bolts'),
    ({'bolts': 'a', 'accel_amplitudes': 'loud'}, 'accel_amplitudes must be numbers')])
def test_plan_rejects_with_reason(kwargs, reason):
    bolts = kwargs.pop('bolts')
    with pytest.raises(ValueError, match=reason):
        monitored_bolts(bolt_namespaces(bolts), **kwargs)


def test_launch_file_valid():
    py_compile.compile(LAUNCH, doraise=True)
    try:
        import launch_ros  # noqa: F401
    except ImportError:
        pytest.skip('no launch_ros here: compiled only')
    import importlib.util
    spec = importlib.util.spec_from_file_location('monitored_launch', LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.generate_launch_description().entities


def test_two_bolts_each_watched_in_their_namespace(ros_context):
    """The plan run in one process: each monitor reports on its own bolt's topic."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from diagnostic_msgs.msg import DiagnosticArray

    from bolt_vib_ros.monitor.run import build_nodes

    plan = monitored_bolts(bolt_namespaces('bolt_1,bolt_2'), preloads='45,20',
                           real_time_factor='0', monitor={'diagnostics_rate': 5.0, 'window': 0.25})
    nodes = build_nodes(plan, context=ros_context)
    probe = rclpy.create_node('probe', context=ros_context)
    seen = {}

    def on_diag(msg):
        for st in msg.status:
            if 'bolt_monitor: ' in st.name:
                seen[st.name] = {v.key: v.value for v in st.values} | {'hw': st.hardware_id}
    probe.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 100)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in nodes + [probe]:
        executor.add_node(node)
    names = ['/bolt_1/bolt_monitor: /bolt_1/clamp_force',
             '/bolt_2/bolt_monitor: /bolt_2/clamp_force']
    try:
        assert spin_until(executor, lambda: all(
            seen.get(n, {}).get('window_start_s', 'n/a') not in ('n/a', '0') for n in names),
            60.0), seen.keys()
        assert seen[names[0]]['hw'] == '/bolt_1/clamp_force'
        # Each watches its own bolt: the 45 N and the 20 N pre-load.
        assert float(seen[names[0]]['mean_clamp_force_N']) == pytest.approx(45.0, abs=2.0)
        assert float(seen[names[1]]['mean_clamp_force_N']) == pytest.approx(20.0, abs=2.0)
    finally:
        executor.shutdown()
        for node in nodes + [probe]:
            node.destroy_node()
