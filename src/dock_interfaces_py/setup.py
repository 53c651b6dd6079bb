from setuptools import find_packages, setup

package_name = 'dock_interfaces_py'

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
    maintainer='dock_sim developers',
    maintainer_email='dock-sim@example.com',
    description='dock_sim graph contract: names, parameter specs and QoS profiles',
    license='Apache-2.0',
)
