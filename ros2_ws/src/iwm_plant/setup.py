from glob import glob

from setuptools import find_packages, setup

package_name = 'iwm_plant'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['config/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/iwm_plant/config', glob('iwm_plant/config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='IWM suspension team',
    maintainer_email='iwm.suspension.team@gmail.com',
    description='Plant node (IWM-suspension and SRM air-gap dynamics at 1 kHz on steady-clock deadlines, or lockstep).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'plant_node = iwm_plant.entry:plant_node',
        ],
    },
)
