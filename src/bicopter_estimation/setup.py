from glob import glob

from setuptools import find_packages, setup

package_name = 'bicopter_estimation'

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
    description=("Attitude estimation: the paper's complementary filter, MultiWii's gravity-vector "
                 'filter, a bias-estimating quaternion filter and a VQF backend; node '
                 'attitude_estimator.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'attitude_estimator = bicopter_estimation.executables:attitude_estimator',
        ],
        # node classes for bicopter_common's container (composed processes)
        'bicopter_nodes': [
            'attitude_estimator = bicopter_estimation.estimator_node:AttitudeEstimatorNode',
        ],
    },
)
