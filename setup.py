"""ament_python package setup of bolt_vib_ros.

``install`` and ``develop`` (what ``colcon build`` and ``pip install`` run) end by compiling
the numba kernels into the user's cache (``python -m bolt_vib_ros.core.warm``, docs/speed.md),
so that the first ``ros2 run`` does not wait for it. Warming is best effort: if it fails or
``BOLT_VIB_ROS_NO_WARM=1`` is set, the install still succeeds and the first run compiles.
"""

from glob import glob
import os
import subprocess
import sys

from setuptools import find_packages, setup
from setuptools.command.develop import develop
from setuptools.command.install import install

package_name = 'bolt_vib_ros'
_HERE = os.path.dirname(os.path.abspath(__file__))
#: Seconds the warm-up may take before the install goes on without it.
WARM_TIMEOUT_S = 900


def warm_kernels():
    """Run the core's warm-up in a subprocess from these sources; never raises."""
    if os.environ.get('BOLT_VIB_ROS_NO_WARM') == '1':
        return
    print('bolt_vib_ros: compiling the numba kernels into the cache (once per source change)',
          flush=True)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [_HERE] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    try:
        r = subprocess.run([sys.executable, '-m', 'bolt_vib_ros.core.warm'], env=env,
                           cwd=_HERE, timeout=WARM_TIMEOUT_S, capture_output=True, text=True)
        message = (r.stdout or r.stderr).strip().splitlines()[-1:] or ['']
        if r.returncode != 0:
            message = [f'warning: warm-up failed (exit {r.returncode}), the first run will '
                       f'compile: {message[0]}']
    except (OSError, subprocess.SubprocessError) as e:
        message = [f'warning: warm-up not run, the first run will compile: {e}']
    print(f'bolt_vib_ros: {message[0]}', flush=True)


class InstallAndWarm(install):
    """``install``, then :func:`warm_kernels`."""

    def run(self):
        super().run()
        warm_kernels()


class DevelopAndWarm(develop):
    """``develop`` (colcon's ``--symlink-install``), then :func:`warm_kernels`."""

    def run(self):
        super().run()
        warm_kernels()


setup(
    name=package_name,
    version='0.1.0',
    # The dashboard's page and scripts are a package of data files (setuptools' own advice).
    packages=find_packages(exclude=['test']) + ['bolt_vib_ros.dashboard.static'],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/dashboard/static', glob('bolt_vib_ros/dashboard/static/*')),
    ],
    install_requires=['setuptools', 'numpy', 'numba'],
    package_data={'bolt_vib_ros.dashboard.static': ['*']},
    include_package_data=True,
    zip_safe=False,
    maintainer='bolt_vib_ros developers',
    maintainer_email='bolt_vib_ros@example.com',
    description='A virtual bolt for ROS 2 (Basava-Hess single-bolt assembly model).',
    license='Apache-2.0',
    tests_require=['pytest'],
    cmdclass={'install': InstallAndWarm, 'develop': DevelopAndWarm},
    entry_points={
        'console_scripts': [
            'sim_node = bolt_vib_ros.sim.node:main',
            'study = bolt_vib_ros.study.cli:main',
            'bench = bolt_vib_ros.bench:main',
            'monitor = bolt_vib_ros.monitor.node:main',
            'dashboard = bolt_vib_ros.dashboard.node:main',
            'record = bolt_vib_ros.record.cli:main',
        ],
    },
)
