"""Where the package's data (config/, bags/) lives: source tree, colcon install or pip install.

No rclpy import here, so the pure core (e.g. scene loading) can use it too.
"""
import sys
from pathlib import Path

PACKAGE_NAME = 'garment_insertion_ros'
_SOURCE_ROOT = Path(__file__).resolve().parents[2]


def _source_tree():
    """The repository root when running from a checkout or an editable install, else None."""
    return _SOURCE_ROOT if (_SOURCE_ROOT / 'package.xml').is_file() else None


def _ament_share():
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(PACKAGE_NAME))
    except (PackageNotFoundError, OSError):  # OSError: AMENT_PREFIX_PATH unset (plain pip / venv)
        return None


def package_data_roots():
    """Candidate roots, most specific first: the checkout itself (always current), the ament index
    (colcon install), then sys.prefix/share (plain, non-editable pip install of data_files)."""
    roots = [_source_tree(), _ament_share(), Path(sys.prefix) / 'share' / PACKAGE_NAME]
    return [root for root in roots if root is not None and root.is_dir()]


def data_dir(name):
    """The first existing ``<root>/<name>`` directory (e.g. 'config', 'bags'); FileNotFoundError if none."""
    for root in package_data_roots():
        if (root / name).is_dir():
            return root / name
    raise FileNotFoundError(f"no '{name}' directory for {PACKAGE_NAME}: looked in the source tree "
                            f'{_SOURCE_ROOT}, the ament index and {Path(sys.prefix) / "share" / PACKAGE_NAME}')


def config_dir():
    return data_dir('config')


def config_file(name):
    """Path of ``config/<name>`` (``.yaml`` appended when missing); FileNotFoundError if absent."""
    if not Path(name).suffix:
        name = f'{name}.yaml'
    path = config_dir() / name
    if not path.is_file():
        raise FileNotFoundError(f'config file {path} does not exist')
    return path
