from glob import glob

from setuptools import find_packages, setup

package_name = 'bicopter_control'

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
        'Attitude control: textbook and MultiWii PID, the bicopter (BI) mixer with arming'
        ' and failsafe, setpoint sources, altitude loop, pole-placement tuning; nodes '
        'pid, mixer, setpoint.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'pid = bicopter_control.executables:pid',
            'mixer = bicopter_control.executables:mixer',
            'setpoint = bicopter_control.executables:setpoint',
        ],
        # node classes for bicopter_common's container (composed processes)
        'bicopter_nodes': [
            'pid = bicopter_control.pid_node:PidNode',
            'mixer = bicopter_control.mixer_node:MixerNode',
            'setpoint = bicopter_control.setpoint_node:SetpointNode',
        ],
    },
)
