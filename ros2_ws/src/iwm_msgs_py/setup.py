
from setuptools import find_packages, setup

package_name = 'iwm_msgs_py'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['config/*.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', ['iwm_msgs_py/config/fastdds.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='IWM suspension team',
    maintainer_email='iwm.suspension.team@gmail.com',
    description='Topic names, QoS profiles and message mappings (standard ROS 2 messages) for the IWM graph.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [

        ],
    },
)
