from glob import glob

from setuptools import find_packages, setup

package_name = 'bicopter_virtual_board'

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
        'A virtual MultiWii 2.4 BI flight board: the firmware loop (estimator, angle-mode '
        'PID, BI mixer) on the simulated bicopter, answering MSP as MultiWii or Betaflight on '
        'a pty or TCP port; process virtual_board.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'virtual_board = bicopter_virtual_board.executables:virtual_board',
        ],
    },
)
