from glob import glob

from setuptools import find_packages, setup

package_name = 'bicopter_sim'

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
        'Newton-Euler bicopter plant (tilt rotors, ESC/motor and servo models, test-bed '
        'rig, wind) and MPU6050 IMU model; nodes plant and imu.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'plant = bicopter_sim.executables:plant',
            'imu = bicopter_sim.executables:imu',
        ],
        # node classes for bicopter_common's container (composed processes)
        'bicopter_nodes': [
            'plant = bicopter_sim.plant_node:PlantNode',
            'imu = bicopter_sim.imu_node:ImuNode',
        ],
    },
)
