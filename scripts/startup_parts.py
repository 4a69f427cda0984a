"""Where a warm start of sim_node spends its time before the first sample (issue 20).

Each stage is a fresh Python process that does one more part of what the node does before
its first tick; its wall time from spawn to exit is measured (median of --repeats), so a
stage's increment over the previous is the cost of that part. The last row is the whole
node: from spawning ``python -m bolt_vib_ros.sim.node`` to its first clamp_force at a
sensor-QoS subscriber of this process. The numba cache must be warm (run ``python -m
bolt_vib_ros.core.warm`` first). Run in the checkout to measure, with the venv:

    PYTHONPATH=. .venv/bin/python scripts/startup_parts.py --repeats 5
"""

import argparse
import os
import signal
import statistics
import subprocess
import sys
import time

STAGES = (
    ('python, no ROS re-exec', 'pass', True),
    ('python with the ROS wheels re-exec', 'pass', False),
    ('+ import rclpy', 'import rclpy', False),
    ('+ import numba', 'import rclpy, numba', False),
    ('+ import the node module', 'import rclpy, numba; import bolt_vib_ros.sim.node', False),
    ('+ load the kernels from the cache', 'import rclpy; import bolt_vib_ros.sim.node; '
     'from bolt_vib_ros.sim.run import warm; from bolt_vib_ros.core import BoltParameters; '
     'warm(BoltParameters(), 1e-6, 5.0)', False),
    ('+ rclpy.init, a node, shutdown', 'import rclpy; import bolt_vib_ros.sim.node; '
     'from bolt_vib_ros.sim.run import warm; from bolt_vib_ros.core import BoltParameters; '
     'warm(BoltParameters(), 1e-6, 5.0); rclpy.init(); n = rclpy.create_node("probe"); '
     'n.destroy_node(); rclpy.shutdown()', False),
)


def wall(code, no_reexec):
    env = dict(os.environ)
    if no_reexec:
        # What the bootstrapper's exec would set: skip the exec (imports no ROS library).
        env['_ROS_WHEELS_BOOTSTRAP_COMPLETE'] = '1'
    start = time.perf_counter()
    subprocess.run([sys.executable, '-c', code], env=env, check=True)
    return time.perf_counter() - start


def first_sample(timeout=120.0):
    """Wall s from spawning the node to its first clamp_force at a sensor-QoS subscriber."""
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import qos_profile_sensor_data

    from bolt_vib_ros.bench._proc import Session, stamped, stop
    with Session() as session:
        probe = session.node('startup_parts_probe')
        arrivals = stamped(probe, WrenchStamped, 'clamp_force', qos_profile_sensor_data)
        session.spin_until(lambda: False, 1.0, 0.05)
        start = time.perf_counter()
        proc = subprocess.Popen([sys.executable, '-m', 'bolt_vib_ros.sim.node'],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            session.spin_until(lambda: arrivals or proc.poll() is not None, timeout, 0.01)
        finally:
            stop(proc, signal.SIGTERM)
        if not arrivals:
            raise SystemExit(f'no clamp_force from the node (exit {proc.returncode})')
        return arrivals[0][0] - start


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeats', type=int, default=5)
    args = ap.parse_args()
    load = os.getloadavg()[0]
    print(f'{"stage":40s} {"median s":>9s} {"increment s":>12s}   (repeats {args.repeats})')
    previous = 0.0
    for name, code, no_reexec in STAGES:
        t = statistics.median(wall(code, no_reexec) for _ in range(args.repeats))
        print(f'{name:40s} {t:9.3f} {t - previous:12.3f}')
        previous = t
    t = statistics.median(first_sample() for _ in range(args.repeats))
    print(f'{"the node: first clamp_force received":40s} {t:9.3f} {t - previous:12.3f}')
    print(f'load average {load:.2f} -> {os.getloadavg()[0]:.2f}, {os.cpu_count()} cpus')


if __name__ == '__main__':
    main()
