from setuptools import find_packages, setup

package_name = 'bicopter_cli'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # a colcon install puts <prefix>/bin on PATH (colcon-core's path hook): `bicopter` there
        # runs the console script that `ros2 run bicopter_cli bicopter` runs
        ('bin', ['bin/bicopter']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Bicopter developers',
    maintainer_email='bicopter@example.com',
    description=(
        'The bicopter command: the ros2 CLI verbs a plain virtual environment lacks (run, '
        'node, topic, param, bag) and the project\'s own (launch, record, replay, analyze, '
        'experiment, tune, autotune, sweep, gui, msp).'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'bicopter = bicopter_cli.main:main',
        ],
    },
)
