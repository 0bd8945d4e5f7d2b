from glob import glob

from setuptools import find_packages, setup

package_name = 'deprover_control'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='deprover team',
    maintainer_email='deprover@example.com',
    description='deprover onboard software: estimator, thermal controller, motor driver.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'attitude_estimator = deprover_control.nodes.attitude_estimator:main',
            'thermal_controller = deprover_control.nodes.thermal_controller:main',
            'motor_driver = deprover_control.nodes.motor_driver:main',
        ],
    },
)
