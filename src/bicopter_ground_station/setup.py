from glob import glob

from setuptools import find_packages, setup

package_name = 'bicopter_ground_station'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/web', glob('web/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Bicopter developers',
    maintainer_email='bicopter@example.com',
    description=('Ground station: live web page of the graph (plots, gains, arming, setpoints, '
                 'recording) and a Foxglove WebSocket endpoint; node ground_station.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'ground_station = bicopter_ground_station.executables:ground_station',
        ],
    },
)
