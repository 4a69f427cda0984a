"""ament_python package setup of bolt_vib_ros."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'bolt_vib_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/dashboard/static', glob('bolt_vib_ros/dashboard/static/*')),
    ],
    install_requires=['setuptools', 'numpy', 'numba'],
    package_data={'bolt_vib_ros.dashboard': ['static/*']},
    include_package_data=True,
    zip_safe=False,
    maintainer='bolt_vib_ros developers',
    maintainer_email='bolt_vib_ros@example.com',
    description='A virtual bolt for ROS 2 (Basava-Hess single-bolt assembly model).',
    license='Apache-2.0',
    tests_require=['pytest'],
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
