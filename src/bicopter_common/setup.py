from glob import glob

from setuptools import find_packages, setup

package_name = 'bicopter_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # the Fast DDS profile bicopter_common.env points every process at, beside the module
    package_data={package_name: ['fastdds_loopback.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Bicopter developers',
    maintainer_email='bicopter@example.com',
    description=('Shared ROS plumbing for the bicopter nodes: QoS profiles, parameter '
                 'descriptors, diagnostics, node entry point, loopback environment.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'container = bicopter_common.executables:container',
        ],
    },
)
