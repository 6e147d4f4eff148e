"""The one lookup for the files the package ships outside its Python modules (config/, config/scenes/,
bags/, launch/, package.xml), the same from a source checkout, a pip editable install, a plain pip install
and a colcon install (plain or ``--symlink-install``).

No rclpy import here, so the pure core (config loaders, scene loading) uses it too.
"""
import os
import sys
from pathlib import Path

PACKAGE_NAME = 'garment_insertion_ros'
# The checkout holding this module, if it is one: package.xml sits two levels above ros/paths.py. A
# `colcon build --symlink-install` imports the package through a symlink into the source tree, so the
# resolved path is the checkout there too.
_SOURCE_ROOT = Path(__file__).resolve().parents[2]
# Not resolved: the install prefix is read from where the module was imported.
_MODULE_FILE = Path(os.path.abspath(__file__))


def _source_tree():
    """The repository root when running from a checkout or an editable install, else None."""
    return _SOURCE_ROOT if (_SOURCE_ROOT / 'package.xml').is_file() else None


def _own_install_share():
    """<prefix>/share/<package> of the prefix this module is installed in (colcon's plain install, or pip
    into a venv or ~/.local), found without the ament index: a node started by its full path in
    <prefix>/lib/<package>/ without a sourced workspace still reads its own install's files."""
    site_packages = _MODULE_FILE.parents[2]   # <prefix>/lib/pythonX.Y/site-packages/<package>/ros/paths.py
    if site_packages.name not in ('site-packages', 'dist-packages'):
        return None
    return site_packages.parents[2] / 'share' / PACKAGE_NAME


def _ament_share():
    """share/<package> of the first prefix on AMENT_PREFIX_PATH that has the package in its ament index."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(PACKAGE_NAME))
    except (PackageNotFoundError, OSError, ValueError):  # OSError: AMENT_PREFIX_PATH unset (plain pip / venv)
        return None


def package_data_roots():
    """Where shipped files are looked up, first match wins: the checkout itself (always current), the
    share/ folder of the prefix this module is installed in, the ament index, then
    ``<sys.prefix>/share/<package>`` (a plain pip install's data_files)."""
    roots = []
    for root in (_source_tree(), _own_install_share(), _ament_share(),
                 Path(sys.prefix) / 'share' / PACKAGE_NAME):
        if root is not None and root.is_dir() and root not in roots:
            roots.append(root)
    return roots


def _looked_in():
    places = [f'the source tree {_SOURCE_ROOT}']
    own = _own_install_share()
    if own is not None:
        places.append(str(own))
    places += ['the ament index (AMENT_PREFIX_PATH=%r)' % os.environ.get('AMENT_PREFIX_PATH', ''),
               str(Path(sys.prefix) / 'share' / PACKAGE_NAME)]
    return ', '.join(places)


def package_file(relative):
    """Path of a shipped file or folder, ``relative`` to the package's share root (e.g.
    'config/perception.yaml', 'config/scenes', 'bags/gown_head', 'launch'): the first root of
    ``package_data_roots()`` that has it. FileNotFoundError names every place looked in."""
    relative = Path(relative)
    if relative.is_absolute():
        raise ValueError(f'{relative} is absolute; give a path relative to the package share folder')
    for root in package_data_roots():
        if (root / relative).exists():
            return root / relative
    raise FileNotFoundError(f"{PACKAGE_NAME} ships no '{relative}': it does not exist in {_looked_in()}")


def package_file_candidates(relative):
    """Every existing ``<root>/<relative>`` in lookup order (e.g. all config/scenes folders, to list the
    scene names any of them offers)."""
    return [root / relative for root in package_data_roots() if (root / relative).exists()]


def data_dir(name):
    """The shipped folder ``name`` (e.g. 'config', 'bags'); FileNotFoundError if none."""
    path = package_file(name)
    if not path.is_dir():
        raise FileNotFoundError(f'{path} is not a directory')
    return path


def config_dir():
    return data_dir('config')


def config_file(name):
    """Path of ``config/<name>`` (``.yaml`` appended when missing); FileNotFoundError if absent."""
    if not Path(name).suffix:
        name = f'{name}.yaml'
    return package_file(Path('config') / name)


def installed_prefix():
    """The install prefix the ament index gives for the package (a sourced colcon workspace), else None."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    except ImportError:
        return None
    try:
        return Path(get_package_prefix(PACKAGE_NAME))
    except (PackageNotFoundError, OSError, ValueError):
        return None


def installed_executable(name):
    """``<prefix>/lib/<package>/<name>``, where ``ros2 run garment_insertion_ros <name>`` finds it, when
    the package is in the ament index and has that executable; else None."""
    prefix = installed_prefix()
    if prefix is None:
        return None
    path = prefix / 'lib' / PACKAGE_NAME / name
    return path if path.is_file() and os.access(path, os.X_OK) else None
