"""``record``: the bolt's topics into an MCAP file in the rosbag2 layout.

    ros2 run bolt_vib_ros record --output run.mcap [--topics T ...] [--duration S]
    python -m bolt_vib_ros.record --output run.mcap --namespace bolt1 --clock

Writes each message as it came from DDS (reliable, deep queue); Ctrl-C, SIGTERM or the end of
``--duration`` close the file (a complete MCAP) and print the count per topic. Exit codes: 0
done, 1 ``--require`` and a topic got nothing, 2 bad arguments or output path.
"""

import argparse
import importlib
import os
import sys
import time

import rclpy
from rclpy.exceptions import InvalidTopicNameException
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from rclpy.validate_topic_name import validate_topic_name

from bolt_vib_ros.ros.process import StopFlag
from bolt_vib_ros.record.mcap import TOPIC_TYPES, McapRos2Writer, resolve

NODE_NAME = 'bolt_record'
#: Topics recorded by default (relative ones under ``--namespace``).
DEFAULT_TOPICS = ('clamp_force', 'bolt_twist', 'contact_forces', '/diagnostics')
#: Subscriptions: 10 s of a 1 kHz topic may wait in the queue without a loss.
RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: Seconds to wait for an unknown topic to appear on the graph (to learn its type).
DISCOVERY_TIMEOUT = 5.0
#: Seconds after the start at which topics without a publisher are named in a warning.
SILENT_AFTER = 3.0


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog='record', description='Record the bolt\'s topics into an MCAP file (rosbag2 '
        'layout: ros2msg schemas, CDR, receive and publish times).')
    parser.add_argument('--output', '-o', required=True, help='output .mcap file')
    parser.add_argument('--topics', nargs='+', default=list(DEFAULT_TOPICS), metavar='TOPIC',
                        help='topics to record, relative ones under --namespace (default: '
                        + ' '.join(DEFAULT_TOPICS) + ')')
    parser.add_argument('--clock', action='store_true', help='also record /clock')
    parser.add_argument('--namespace', default='', help='namespace of the bolt (default: none)')
    parser.add_argument('--duration', type=float, default=None, metavar='S',
                        help='stop after S seconds of wall time (default: until Ctrl-C)')
    parser.add_argument('--compression', choices=('zstd', 'lz4', 'none'), default='zstd')
    parser.add_argument('--require', action='store_true',
                        help='exit 1 if a topic got no message (for scripts)')
    args = parser.parse_args(argv)
    if args.duration is not None and not args.duration > 0:
        parser.error(f'--duration must be > 0 s, got {args.duration:g}')
    out_dir = os.path.dirname(os.path.abspath(args.output))
    if not os.path.isdir(out_dir):
        parser.error(f'--output: directory {out_dir} does not exist')
    if args.clock and '/clock' not in args.topics:
        args.topics.append('/clock')
    for topic in args.topics:
        try:
            validate_topic_name(resolve(topic, args.namespace))
        except InvalidTopicNameException as exc:
            parser.error(f'--topics / --namespace: {str(exc).splitlines()[0].rstrip(":")}: '
                         f'{resolve(topic, args.namespace)!r}')
    return args


def subscribe(node, writer, topics):
    """Subscribe ``node`` to ``topics`` (``{full name: pkg/msg/Name}``), each message written
    into ``writer`` as it came (CDR, receive and send times)."""
    for topic, typename in topics.items():
        writer.add_topic(topic, typename)
        package, _, name = typename.split('/')

        def on_message(data, info, topic=topic):
            received = info.get('received_timestamp') or time.time_ns()
            writer.write_raw(topic, data, received, info.get('source_timestamp') or received)
        node.create_subscription(getattr(importlib.import_module(f'{package}.msg'), name),
                                 topic, on_message, RECORD_QOS, raw=True)


def discover_types(node, topics, timeout=DISCOVERY_TIMEOUT):
    """``{topic: type}`` of ``topics`` from the ROS graph; LookupError naming those that did
    not appear within ``timeout`` s."""
    found = {}
    deadline = time.monotonic() + timeout
    while True:
        found.update((name, types[0]) for name, types in node.get_topic_names_and_types()
                     if name in topics and types)
        missing = [t for t in topics if t not in found]
        if not missing or time.monotonic() > deadline:
            break
        time.sleep(0.1)
    if missing:
        raise LookupError(f'no publisher of {", ".join(missing)} within {timeout:g} s: '
                          'type unknown (the bolt\'s own topics need no publisher)')
    return found


def main(args=None):
    """Entry point of ``record``: a signal only sets a flag and wakes the executor (as in
    :func:`bolt_vib_ros.ros.process.run`), so a second one cannot interrupt the shutdown."""
    argv = sys.argv if args is None else args
    opts = parse_args(remove_ros_args(argv)[1:])
    context = rclpy.Context()
    rclpy.init(args=argv, context=context, signal_handler_options=SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor(context=context)
    stop = StopFlag(executor.wake)
    stop.install()
    log = rclpy.logging.get_logger(NODE_NAME)
    node = writer = None
    code = 0
    started = time.monotonic()
    try:
        node = rclpy.create_node(NODE_NAME, context=context)
        executor.add_node(node)
        topics = {resolve(t, opts.namespace): TOPIC_TYPES[t] for t in opts.topics
                  if t in TOPIC_TYPES}
        unknown = [resolve(t, opts.namespace) for t in opts.topics if t not in TOPIC_TYPES]
        if unknown:
            topics.update(discover_types(node, unknown))
        writer = McapRos2Writer(opts.output, compression=opts.compression)
        subscribe(node, writer, topics)
        log.info(f'recording {", ".join(topics)} into {opts.output}'
                 + (f' for {opts.duration:g} s' if opts.duration else ' until Ctrl-C'))
        warned = False
        while not stop.set and not (
                opts.duration and time.monotonic() - started >= opts.duration):
            if not warned and time.monotonic() - started >= SILENT_AFTER:
                warned = True
                silent = [t for t in topics if node.count_publishers(t) == 0]
                if silent:
                    log.warning(f'no publisher of {", ".join(silent)} after {SILENT_AFTER:g} s '
                                '(is the bolt running, in this ROS_DOMAIN_ID and namespace?)')
            executor.spin_once(timeout_sec=0.1 if not opts.duration else min(
                0.1, max(0.0, opts.duration - (time.monotonic() - started))))
    except (LookupError, OSError) as exc:
        log.fatal(str(exc))
        code = 2
    finally:
        stop.ignore_further()
        if writer is not None:
            writer.close()
            total = sum(writer.counts.values())
            lines = ', '.join(f'{t} {n}' for t, n in writer.counts.items())
            print(f'wrote {total} messages to {opts.output} in '
                  f'{time.monotonic() - started:.1f} s: {lines}', flush=True)
            empty = [t for t, n in writer.counts.items() if n == 0]
            if empty:
                print(f'nothing received on {", ".join(empty)}', flush=True)
                code = code or (1 if opts.require else 0)
        if node is not None:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    return code
