from glob import glob

from setuptools import find_packages, setup

package_name = 'vehicle_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={'vehicle_sim': ['msg_definitions/*.msg']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools', 'numpy', 'numba', 'pyyaml', 'mcap', 'zstandard', 'matplotlib'],
    zip_safe=True,
    maintainer='vehicle_sim developers',
    maintainer_email='vehicle-sim@example.org',
    description='Real-time linear single-track vehicle and steering-system simulator for ROS 2.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'vehicle_sim_node = vehicle_sim.node:main',
            'vehicle_sim_maneuver = vehicle_sim.maneuver:main',
            'vehicle_sim_characteristics = vehicle_sim.characteristics:main',
            'vehicle_sim_bag = vehicle_sim.bag_cli:main',
            'vehicle_sim_test = vehicle_sim.standard_tests.cli:main',
        ],
    },
)
