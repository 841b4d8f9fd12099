"""ament_python package krpm_ros (built with colcon; see scripts/setup.sh)."""
import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'krpm_ros'


def files(pattern):
    """Regular files matching pattern (install_data rejects directories)."""
    return sorted(f for f in glob(pattern) if os.path.isfile(f))


def tree(src, dst):
    """data_files entries that install every file under src into dst, keeping subfolders."""
    entries = []
    for root, dirs, names in os.walk(src):
        dirs.sort()
        paths = [os.path.join(root, n) for n in sorted(names)]
        if paths:
            entries.append((os.path.normpath(os.path.join(dst, os.path.relpath(root, src))), paths))
    return entries


share = os.path.join('share', package_name)
setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        (share, ['package.xml']),
        (os.path.join(share, 'config'), files('config/*')),   # arm files (YAML, URDF), parameters
        (os.path.join(share, 'launch'), files('launch/*')),
    ] + tree('bags', os.path.join(share, 'bags')),
    maintainer='krpm_ros maintainers',
    maintainer_email='krpm@example.com',
    description='Optimal resolved rate control of redundant arms with reach-limit avoidance.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'rrl_node = krpm_ros.nodes.rrl_node:main',
            'mock_arm_node = krpm_ros.nodes.mock_arm_node:main',
            'sim_arm_node = krpm_ros.nodes.sim_arm_node:main',
            'bag_record = krpm_ros.tools.bag_record:main',
            'bag_play = krpm_ros.tools.bag_play:main',
            'bag_info = krpm_ros.tools.bag_info:main',
            'plot_bag = krpm_ros.tools.plot_bag:main',
            'demo = krpm_ros.demo.runner:main',
            'study = krpm_ros.tools.study:main',
        ],
    },
)
