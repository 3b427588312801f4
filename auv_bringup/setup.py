"""ament_python package auv_bringup (installable with colcon or pip): the launch files of
the whole system, the vehicle profiles and the runner auv-sim. It stands above every other
package of the project."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'auv_bringup'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['profiles/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/launch', glob('launch/*_launch.py')),
        (f'share/{PACKAGE}/profiles', glob(f'{PACKAGE}/profiles/*.yaml')),
    ],
    install_requires=['setuptools'],
    # auv-sweep's report draws its figures with it where it is installed
    extras_require={'plots': ['matplotlib']},
    zip_safe=False,
    maintainer='AUV adaptive control maintainers',
    maintainer_email='maintainers@auv-adaptive-control.invalid',
    description=('Bring-up of the AUV adaptive tracking system: launch files for simulation '
                 'and vehicles, the vehicle profiles, the runners auv-sim (offline, batch '
                 'and DDS runs) and auv-vehicle, the operator CLI auv-ctl, and auv-sweep '
                 '(many offline runs on a Dask cluster)'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['auv-sim = auv_bringup.cli:main',
                            'auv-sweep = auv_bringup.sweep.command:main',
                            'auv-vehicle = auv_bringup.vehicle_runner:main',
                            'auv-ctl = auv_bringup.ctl:main'],
        # auv-bag's subcommands and controller description that need the laws
        'auv_bag.commands': [
            'rerun-controller = auv_bringup.bag_commands:add_rerun_controller',
            'identify = auv_bringup.identification.commands:add_identify',
            'whatif = auv_bringup.identification.commands:add_whatif'],
        'auv_bag.controllers': [
            'auv_adaptive_control = auv_bringup.bag_commands:describe_controller'],
    },
)
