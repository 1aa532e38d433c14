from glob import glob

from setuptools import find_packages, setup

package_name = 'iwm_controller'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['config/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/iwm_controller/config', glob('iwm_controller/config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='IWM suspension team',
    maintainer_email='iwm.suspension.team@gmail.com',
    description='Semi-active damper controller node: skyhook, groundhook, hybrid and clipped-optimal laws, law and gains changeable at run time.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'controller_node = iwm_controller.entry:controller_node',
        ],
    },
)
