"""ament_python / pip build script for garment_insertion_ros.

Works both under colcon on a ROS 2 Jazzy install (data_files land in share/, executables in
lib/garment_insertion_ros through setup.cfg, so ``ros2 run`` finds them) and under plain pip, where the
same console scripts land on PATH.
"""
import os
from glob import glob

from setuptools import find_namespace_packages, setup

package_name = 'garment_insertion_ros'


def tree(src):
    """data_files entries installing every file below ``src`` into share/<pkg>/<src>, keeping folders."""
    entries = {}
    for path in glob(os.path.join(src, '**', '*'), recursive=True):
        if os.path.isfile(path):
            dest = os.path.join('share', package_name, os.path.dirname(path))
            entries.setdefault(dest, []).append(path)
    return sorted(entries.items())


def native_extensions():
    """The fused attention kernel (dynamics/csrc) when torch is importable at build time. It is optional:
    without it, or if it fails to compile, dynamics/fast.py uses its torch-only attention."""
    try:
        from torch.utils.cpp_extension import BuildExtension, CppExtension
    except ImportError:
        return [], {}
    kernel = CppExtension(package_name + '.dynamics._sparse_attention',
                          ['garment_insertion_ros/dynamics/csrc/sparse_attention.cpp'],
                          extra_compile_args=['-O3', '-std=c++17'], optional=True)
    return [kernel], {'build_ext': BuildExtension.with_options(use_ninja=False)}


ext_modules, cmdclass = native_extensions()

setup(
    name=package_name,
    version='0.1.0',
    # namespace form: the data folders (checkpoints, robot, test shards) and csrc are listed as packages too,
    # which setuptools wants for folders inside a package whose files it installs
    packages=find_namespace_packages(include=[package_name, package_name + '.*']),
    package_data={package_name: ['data/*', 'data/**/*']},
    include_package_data=True,
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ] + tree('config') + tree('bags') + tree('launch'),
    install_requires=['setuptools'],
    ext_modules=ext_modules,
    cmdclass=cmdclass,
    zip_safe=False,
    maintainer='garment_insertion_ros maintainers',
    maintainer_email='maintainers@garment-insertion.invalid',
    description='ARGCN dynamics + MPC for bimanual garment-opening insertion (robot-assisted dressing).',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},   # the ROS 2 Jazzy ament_python template's form
    entry_points={
        'console_scripts': [
            'garment-insertion = garment_insertion_ros.cli:main',
            'perception_node = garment_insertion_ros.nodes.perception_node:main',
            'dynamics_node = garment_insertion_ros.nodes.dynamics_node:main',
            'mpc_node = garment_insertion_ros.nodes.mpc_node:main',
            'fake_robot_node = garment_insertion_ros.nodes.fake_robot_node:main',
            'arm_bridge_node = garment_insertion_ros.nodes.arm_bridge_node:main',
            'bag_player_node = garment_insertion_ros.nodes.bag_player_node:main',
        ],
    },
)
