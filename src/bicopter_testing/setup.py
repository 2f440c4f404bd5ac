from setuptools import find_packages, setup

package_name = 'bicopter_testing'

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
    description=('Test-only: the process-test harness and the pytest plugins of the bicopter '
                 'suite.'),
    license='Apache-2.0',
)
