from glob import glob

from setuptools import find_packages, setup

package_name = 'iwm_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', glob('launch/*.launch.xml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='IWM suspension team',
    maintainer_email='iwm.suspension.team@gmail.com',
    description='The whole graph started together: the launch file (ros2 launch iwm_bringup graph.launch.xml) and the in-process pytest harness (iwm_bringup.harness.InProcessGraph).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
