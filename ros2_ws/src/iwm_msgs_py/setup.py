from setuptools import find_packages, setup

package_name = 'iwm_msgs_py'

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
    maintainer='IWM suspension team',
    maintainer_email='iwm.suspension.team@gmail.com',
    description='The graph on the wire: its topic, entry and report names (graph), QoS profiles and mappings to standard ROS 2 messages (interfaces), pre-serialised wire layouts (wire) and the stamped header read without deserialising (cdr).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
