from glob import glob

from setuptools import find_packages, setup

package_name = 'iwm_runtime'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['config/*.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('iwm_runtime/config/*.xml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='IWM suspension team',
    maintainer_email='iwm.suspension.team@gmail.com',
    description='What every node process of the graph shares besides its messages: parameters declared from one table, the run loop and its signals, process settings (SCHED_FIFO, CPU, GC), throttled logs, light entry points, the DDS environment and profile, the latched configuration.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
