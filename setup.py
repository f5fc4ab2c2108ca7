"""ament_python package definition of bearing_health."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'bearing_health'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='bearing_health maintainers',
    maintainer_email='maintainers@bearing-health.example.com',
    description='Rolling-element bearing health: simulation, stiffness, spall sizing, ROS 2 nodes',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'bearing-health = bearing_health.cli:main',
            'vibration_source = bearing_health.nodes.vibration_source:main',
            'defect_estimator = bearing_health.nodes.defect_estimator:main',
        ],
    },
)
