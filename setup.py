"""ament_python package krpm_ros (built with colcon; see scripts/setup.sh)."""
import os
import subprocess
import sys
from glob import glob

from setuptools import find_packages, setup
from setuptools.command.develop import develop
from setuptools.command.install import install

package_name = 'krpm_ros'
# The arm warm_up compiles the kernels with, from the source tree: the package share may not be
# on AMENT_PREFIX_PATH yet while colcon builds.
WARM_UP_ARM = os.path.join(os.path.dirname(os.path.realpath(__file__)), 'config', 'krpm4.yaml')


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


def compile_kernels(package_root):
    """Compile the core's numba kernels for the package under package_root, in a subprocess.

    numba caches a kernel in the __pycache__ beside the source file it was imported from (keyed
    on that file's path and contents; krpm_ros.core.kernels adds a folder per version of all the
    kernels' sources), so the package is imported from package_root, first on the
    path and as the working folder, not from the source tree.  A failure (numba missing at build
    time, say) is a warning: rrl_node compiles at start when its cache is missing, and says so.
    """
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join(filter(None, [package_root, os.environ.get('PYTHONPATH')]))}
    run = subprocess.run([sys.executable, '-m', 'krpm_ros.core.warm_up', WARM_UP_ARM], cwd=package_root, env=env,
                         capture_output=True, text=True)
    if run.returncode == 0:
        print(run.stdout.strip())
    else:
        lines = (run.stderr or run.stdout).strip().splitlines() or ['no output']
        print(f'WARNING: krpm_ros: the core was not compiled for {package_root} ({lines[-1]}); '
              'rrl_node will compile it at its first start (about a minute) and say so', file=sys.stderr)


class InstallCompiled(install):
    """`setup.py install` (colcon build), then the kernels compiled for the installed copy."""

    def run(self):
        super().run()
        compile_kernels(os.path.abspath(self.install_lib))


class DevelopCompiled(develop):
    """`setup.py develop` (colcon build --symlink-install), then the kernels compiled for the linked tree."""

    def run(self):
        super().run()
        if not self.uninstall:
            compile_kernels(os.path.abspath(self.egg_path))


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
    cmdclass={'install': InstallCompiled, 'develop': DevelopCompiled},
    entry_points={
        'console_scripts': [
            'rrl_node = krpm_ros.nodes.entry:rrl_node',
            'mock_arm_node = krpm_ros.nodes.entry:mock_arm_node',
            'sim_arm_node = krpm_ros.nodes.entry:sim_arm_node',
            'bag_record = krpm_ros.tools.bag_record:main',
            'bag_play = krpm_ros.tools.bag_play:main',
            'bag_info = krpm_ros.tools.bag_info:main',
            'plot_bag = krpm_ros.tools.plot_bag:main',
            'demo = krpm_ros.demo.runner:main',
            'study = krpm_ros.tools.study:main',
            'collision_matrix = krpm_ros.tools.collision_matrix:main',
        ],
    },
)
