from glob import glob

from setuptools import find_packages, setup

package_name = 'airspring_integrator'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['cases/*.yaml', 'cases/*.csv', 'fastdds.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/cases', glob(package_name + '/cases/*')),
        ('share/' + package_name, [package_name + '/fastdds.xml']),
        # The `airspring` command: installed as it is, not through a console_scripts or
        # develop wrapper (those import importlib.metadata or pkg_resources first; see it).
        ('lib/' + package_name, ['scripts/airspring']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='airspring maintainers',
    maintainer_email='maintainers@airspring.dev',
    description='Newmark time integration and the integrator node of airspring.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'recorder = airspring_integrator.recorder_node:main',
            'replay = airspring_integrator.replay:main',
            'integrator = airspring_integrator.integrator_node:main',
            'live = airspring_integrator.live:main',
            'integrator_sim_composed = airspring_integrator.composed:main',
            'integrator_sim_recorded = airspring_integrator.composed:main_recorded',
            'integrator_hw_composed = airspring_integrator.composed:main_hw',
        ],
    },
)
