"""ament_python package auv_common (installable with colcon or pip): the layer the node
packages share. It imports none of them."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'auv_common'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['config/thrusters/*.yaml'], f'{PACKAGE}.ros': ['fastdds_profiles.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config/thrusters', glob(f'{PACKAGE}/config/thrusters/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='AUV adaptive control maintainers',
    maintainer_email='maintainers@auv-adaptive-control.invalid',
    description=('Shared layer of the AUV adaptive tracking packages: a pure numpy core '
                 '(vehicle parameters, frames, reference samples, validation, metrics, '
                 'thruster allocation) and the ROS 2 glue (topics, QoS, messages, CDR, '
                 'parameters, node main)'),
    license='Apache-2.0',
    entry_points={'console_scripts': []},
)
