"""ament_python package auv_adaptive_control (installable with colcon or pip)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'auv_adaptive_control'
# Node executables live in lib/<pkg>/ where `ros2 run` looks, for colcon and pip alike
# (pip ignores setup.cfg's script_dir, so they are shipped as data files).
NODE_EXECUTABLES = ['bin/controller_node', 'bin/allocator_node']

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml')),
        (f'lib/{PACKAGE}', NODE_EXECUTABLES),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='AUV adaptive control maintainers',
    maintainer_email='maintainers@auv-adaptive-control.invalid',
    description='Adaptive AUV trajectory-tracking controller and thruster allocator',
    license='Apache-2.0',
)
