from glob import glob

from setuptools import find_packages, setup

package_name = 'vehicle_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={'vehicle_sim': ['msg_definitions/*.msg', 'ros/live/foxglove_layout.json']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools', 'numpy', 'numba', 'pyyaml', 'mcap', 'zstandard', 'scipy',
                      'matplotlib', 'pyarrow', 'dask[distributed]'],
    extras_require={'live': ['foxglove-sdk']},     # the Foxglove server (foxglove.port > 0)
    zip_safe=True,
    maintainer='vehicle_sim developers',
    maintainer_email='vehicle-sim@example.org',
    description='Real-time linear single-track vehicle and steering-system simulator for ROS 2.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'vehicle_sim_node = vehicle_sim.ros.node:main',
            'vehicle_sim_maneuver = vehicle_sim.ros.maneuver:main',
            'vehicle_sim_characteristics = vehicle_sim.characteristics:main',
            'vehicle_sim_bag = vehicle_sim.bags.cli:main',
            'vehicle_sim_test = vehicle_sim.standard_tests.cli:main',
            'vehicle_sim_sweep = vehicle_sim.sweep.cli:main',
            'vehicle_sim_identify = vehicle_sim.identify.cli:main',
        ],
        # the closed-loop testing kit (docs/testing.md): fixtures vehicle_sim_node, ...
        'pytest11': ['vehicle_sim = vehicle_sim.testing.plugin'],
    },
)
