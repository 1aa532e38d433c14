from glob import glob

from setuptools import find_packages, setup

package_name = 'iwm_road'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['config/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/iwm_road/config', glob('iwm_road/config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='IWM suspension team',
    maintainer_email='iwm.suspension.team@gmail.com',
    description='Road node: publishes a seeded ISO 8608 road profile ahead of the plant, latched for plants that join later.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'road_node = iwm_road.entry:road_node',
        ],
    },
)
