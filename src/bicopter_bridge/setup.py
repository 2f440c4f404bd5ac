from glob import glob

from setuptools import find_packages, setup

package_name = 'bicopter_bridge'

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
    maintainer='Bicopter developers',
    maintainer_email='bicopter@example.com',
    description=(
        'MSP serial bridge to MultiWii/Betaflight flight boards: the serial link, the '
        'session, arming and gain writes; node serial_bridge.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'serial_bridge = bicopter_bridge.executables:serial_bridge',
        ],
    },
)
