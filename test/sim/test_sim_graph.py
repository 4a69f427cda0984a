"""sim_node on a ROS graph as users drive it: params files under other names and namespaces,
parameters set as text (``ros2 param set``), dump and load, use_sim_time refused."""

import os
import subprocess
import sys

import pytest
import rclpy
import yaml
from rclpy.context import Context
from rclpy.parameter import Parameter

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PARAMS = os.path.join(REPO, 'config', 'params.yaml')


def _custom_params_file(tmp_path, **changes):
    """The shipped params file, keys as shipped, with some values changed."""
    with open(PARAMS) as fh:
        doc = yaml.safe_load(fh)
    (key,) = doc
    doc[key]['ros__parameters'].update(changes)
    path = tmp_path / 'custom.yaml'
    path.write_text(yaml.safe_dump(doc))
    return str(path)


@pytest.mark.parametrize('name, namespace', [('bolt_sim', '/bolt1'), ('left_bolt', None),
                                             ('right_bolt', '/rig/b2')])
def test_params_file_reaches_a_renamed_or_namespaced_node(tmp_path, name, namespace):
    from bolt_vib_ros.sim.node import BoltSimNode
    path = _custom_params_file(tmp_path, preload=33.0, frame_id='custom')
    context = Context()
    rclpy.init(args=['--ros-args', '--params-file', path], context=context,
               domain_id=int(os.environ['ROS_DOMAIN_ID']))
    try:
        node = BoltSimNode(name, namespace=namespace, context=context)
        try:
            assert node.get_parameter('preload').value == 33.0
            assert node.get_parameter('frame_id').value == 'custom'
            assert node.sim.params.preload == 33.0
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


class _Client:
    """Parameter services of the node, as ``ros2 param`` uses them."""

    def __init__(self, ros_context, params=None):
        from node_harness import Harness
        self.h = Harness(ros_context, dict({'publish_rate': 100.0, 'publish_clock': False},
                                           **(params or {})), subscribe=False)

    def call(self, srv, name, request):
        client = self.h.probe.create_client(srv, f'/bolt_sim/{name}')
        try:
            return self.h.call(client, request)
        finally:
            self.h.probe.destroy_client(client)

    def set(self, **values):
        """SetParameters, each value as given (str stays str: YAML 1.1 reads 1e-6 as text)."""
        from rcl_interfaces.srv import SetParameters
        req = SetParameters.Request()
        req.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        return self.call(SetParameters, 'set_parameters', req).results

    def dump(self):
        """``ros2 param dump``: list, get, and a YAML document keyed by the node."""
        from rcl_interfaces.srv import GetParameters, ListParameters
        from rclpy.parameter import parameter_value_to_python
        names = self.call(ListParameters, 'list_parameters',
                          ListParameters.Request()).result.names
        got = self.call(GetParameters, 'get_parameters', GetParameters.Request(names=names))
        values = {n: parameter_value_to_python(v) for n, v in zip(names, got.values)}
        return {'/bolt_sim': {'ros__parameters': values}}

    def close(self):
        self.h.close()


def test_float_parameters_set_as_text(ros_context):
    c = _Client(ros_context)
    try:
        (r,) = c.set(dt='1e-6')
        assert r.successful, r.reason
        (r,) = c.set(dt='2e-6')
        assert r.successful, r.reason
        assert c.h.node.get_parameter('dt').value == 2e-6 and c.h.node.sim.dt == 2e-6
        assert c.h.node.get_parameter('dt').type_ == Parameter.Type.DOUBLE
        (r,) = c.set(preload='40')
        assert r.successful and c.h.node.sim.params.preload == 40.0
        # Text that is no plain number stays text: rclpy rejects its type.
        for bad, why in (('abc', "expected 'Type.DOUBLE' got 'Type.STRING'"),
                         ('1e-3', 'out of range'),
                         ('nan', "expected 'Type.DOUBLE' got 'Type.STRING'")):
            (r,) = c.set(dt=bad)
            assert not r.successful and why in r.reason, (bad, r.reason)
        assert c.h.node.sim.dt == 2e-6
        (r,) = c.set(frame_id='12')                 # text parameters keep text
        assert r.successful and c.h.node.get_parameter('frame_id').value == '12'
    finally:
        c.close()


class _YAML11Dumper(yaml.SafeDumper):
    """Writes floats as repr gives them (1e-06): what a YAML 1.1 reader takes as text."""


_YAML11Dumper.add_representer(float, lambda d, v: d.represent_scalar(
    'tag:yaml.org,2002:str', repr(v)))


@pytest.mark.parametrize('dumper', [yaml.SafeDumper, _YAML11Dumper])
def test_dump_and_load_round_trip_every_parameter(ros_context, tmp_path, dumper):
    """Dump all parameters, change them on the node, load the dump back (``ros2 param
    load`` sets what the YAML reader gives): every value as dumped."""
    c = _Client(ros_context, {'preload': 33.0, 'dt': 2e-6, 'frame_id': 'rig'})
    try:
        dump = c.dump()
        text = yaml.dump(dump, Dumper=dumper)
        (tmp_path / 'dump.yaml').write_text(text)
        for r in c.set(preload=21.0, dt=1e-6, frame_id='other'):
            assert r.successful
        loaded = yaml.safe_load(text)['/bolt_sim']['ros__parameters']
        if dumper is _YAML11Dumper:
            assert loaded['dt'] == '2e-06'          # the case that failed before
        loaded.pop('use_sim_time')
        results = c.set(**loaded)
        bad = [(n, r.reason) for n, r in zip(loaded, results) if not r.successful]
        # Read-only while running (input_type, rclpy's own): rejected with the reason.
        assert {n for n, _ in bad} <= {'input_type', 'start_type_description_service'}, bad
        assert all('read-only' in why for _, why in bad), bad
        for name, value in dump['/bolt_sim']['ros__parameters'].items():
            assert c.h.node.get_parameter(name).value == value, name
    finally:
        c.close()


def test_use_sim_time_is_refused_on_set(ros_context):
    c = _Client(ros_context)
    try:
        (r,) = c.set(use_sim_time=True)
        assert not r.successful and 'use_sim_time is not supported' in r.reason
        assert c.h.node.get_parameter('use_sim_time').value is False
        t = c.h.node.sim.time
        assert c.h.spin_until(lambda: c.h.node.sim.time > t + 0.05, 5.0)   # still running
    finally:
        c.close()


def test_use_sim_time_at_start_exits_2():
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONPATH=REPO)
    proc = subprocess.run([sys.executable, '-m', 'bolt_vib_ros.sim.node', '--ros-args', '-p',
                           'use_sim_time:=true'], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert 'use_sim_time is not supported' in proc.stderr and 'Traceback' not in proc.stderr


def test_a_bolt_that_does_not_publish_the_clock_is_no_publisher_of_it(ros_context):
    """Several bolts on one graph: only the one with publish_clock is a /clock publisher (as
    ``ros2 topic info /clock`` counts them), and enabling it later makes it one."""
    from bolt_vib_ros.sim.node import BoltSimNode
    node = BoltSimNode('quiet_bolt', context=ros_context, parameter_overrides=[
        Parameter('publish_clock', value=False), Parameter('real_time_factor', value=0.0)])
    try:
        def topics():
            return {name for name, _ in node.get_publisher_names_and_types_by_node(
                'quiet_bolt', '/')}
        assert '/clamp_force' in topics() and '/clock' not in topics()
        assert node.set_parameters([Parameter('publish_clock', value=True)])[0].successful
        assert '/clock' in topics()
    finally:
        node.destroy_node()
