from glob import glob

from setuptools import find_packages, setup

package_name = 'iwm_bag'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['config/*.json']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('iwm_bag/config/*.json')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='IWM suspension team',
    maintainer_email='iwm.suspension.team@gmail.com',
    description='Bags: the MCAP recorder of the graph (gap checks, crash-safe writing, the live feed), replay like ros2 bag play, the Foxglove live view, and the offline bag tools without rclpy (read, write, timing, recovery, metadata checks) with the commands score and recover.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder = iwm_bag.entry:recorder',
            'replay = iwm_bag.entry:replay',
            'score = iwm_bag.cli.score:main',
            'recover = iwm_bag.cli.recover:main',
        ],
    },
)
