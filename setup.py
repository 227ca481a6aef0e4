"""Install zone_group_ros: the Python package, the ament marker, package.xml, config/ and the node scripts."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'zone_group_ros'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=[PACKAGE, f'{PACKAGE}.*']),
    package_data={PACKAGE: ['py.typed', 'models/*.onnx', 'models/LICENSE*']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml') + glob('config/*.xml')),
        (f'share/{PACKAGE}/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='zone_group_ros maintainers',
    maintainer_email='maintainers@zone-group-ros.dev',
    description='Pedestrian group detection (zone-based clustering) and tracking for ROS 2.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'zone-group = zone_group_ros.cli.main:main',
            'grouping_node = zone_group_ros.ros.grouping_node:main',
            'detector_node = zone_group_ros.ros.detector_node:main',
            'tracker_node = zone_group_ros.ros.tracker_node:main',
            'markers_node = zone_group_ros.ros.markers_node:main',
            'fusion_node = zone_group_ros.ros.fusion_node:main',
            'bag_player_node = zone_group_ros.ros.tools.bag_player_node:main',
        ],
    },
)
