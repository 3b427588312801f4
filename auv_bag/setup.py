"""ament_python package auv_bag (installable with colcon or pip): the recorder node and
the bag tools. It imports auv_common only; packages above it add subcommands through
entry points (auv_bag/plugins.py)."""
from setuptools import find_packages, setup

PACKAGE = 'auv_bag'
# Node executables live in lib/<pkg>/ where `ros2 run` looks, for colcon and pip alike
# (pip ignores setup.cfg's script_dir, so they are shipped as data files).
NODE_EXECUTABLES = ['bin/recorder_node']

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'lib/{PACKAGE}', NODE_EXECUTABLES),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='AUV adaptive control maintainers',
    maintainer_email='maintainers@auv-adaptive-control.invalid',
    description=('rosbag2 MCAP recording and bag tools of the AUV project: the recorder node, '
                 'and auv-bag (info, analyze, play, repair)'),
    license='Apache-2.0',
    extras_require={'plots': ['matplotlib']},
    entry_points={'console_scripts': ['auv-bag = auv_bag.cli:main']},
)
