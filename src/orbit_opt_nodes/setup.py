from glob import glob

from setuptools import find_packages, setup

package_name = 'orbit_opt_nodes'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={'orbit_opt.solutions': ['*.json'], 'orbit_opt.ephemeris': ['*.json']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='orbit_opt developers',
    maintainer_email='dev@orbit-opt.invalid',
    description='Minimum-fuel low-thrust transfers (paper 000 IHM, paper 001 multi-step) over ROS 2.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'problem_server = orbit_opt_nodes.problem_server:main',
            'de_manager = orbit_opt_nodes.de_manager:main',
            'evaluator = orbit_opt_nodes.evaluator:main',
            'refiner = orbit_opt_nodes.refiner:main',
            'recorder = orbit_opt_nodes.recorder:main',
            'replayer = orbit_opt_nodes.replayer:main',
            'orbit-opt = orbit_opt_nodes.cli:main',
        ],
    },
)
