from setuptools import find_packages, setup

package_name = 'bicopter_msp'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Bicopter developers',
    maintainer_email='bicopter@example.com',
    description=(
        'MSP (MultiWii Serial Protocol) of MultiWii 2.4 and Betaflight boards: framing, '
        'streaming parser, typed payloads, units and axes, poll plans, the host side of a '
        'session; no ROS, no I/O.'
    ),
    license='Apache-2.0',
)
