from glob import glob

from setuptools import find_packages, setup

package_name = 'iwm_core'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['config/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/iwm_core/config', glob('iwm_core/config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='IWM suspension team',
    maintainer_email='iwm.suspension.team@gmail.com',
    description='Pure IWM-suspension science (SRM radial force, 3-DOF/5-DOF models, ISO 8608 roads, fixed-step integrator, metrics, control laws, optimisers; imports no rclpy) and the offline commands simulate, optimize, tune, sweep, ceiling and table5.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'simulate = iwm_core.cli.simulate:main',
            'optimize = iwm_core.cli.optimize:main',
            'tune = iwm_core.cli.tune:main',
            'sweep = iwm_core.cli.sweep:main',
            'ceiling = iwm_core.cli.ceiling:main',
            'table5 = iwm_core.cli.table5:main',
        ],
    },
)
