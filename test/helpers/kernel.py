"""Whether the tests of the compiled attention kernel (dynamics/csrc, built by setup.py) run, skip or fail.

Every build builds the kernel: `make setup` (pip editable, in place), `colcon build` (into the install
prefix) and `colcon build --symlink-install` (in place, through the symlinked build folder). A missing
kernel is then a build failure and its tests fail, with one exception: `colcon test` after a plain
`colcon build` imports the package from the source tree (pytest runs there with the source folder first
on sys.path), a tree that no build touched. There the kernel tests skip and say why.
"""
import importlib
import json
import os
from importlib import metadata
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

KERNEL_MODULE = 'garment_insertion_ros.dynamics._sparse_attention'
DISTRIBUTION = 'garment_insertion_ros'


def editable_sources():
    """Source folders that pip installed the package from in editable mode (direct_url.json)."""
    folders = set()
    for dist in metadata.distributions():
        name = (dist.metadata['Name'] or '').replace('-', '_').lower()
        text = dist.read_text('direct_url.json') if name == DISTRIBUTION else None
        if text:
            info = json.loads(text)
            url = urlparse(info.get('url', ''))
            if info.get('dir_info', {}).get('editable') and url.scheme == 'file':
                folders.add(Path(unquote(url.path)).resolve())
    return folders


def missing_kernel_reason(package_dir, allow_missing, editable):
    """Why the kernel tests skip when the kernel does not import (None: they must fail). ``package_dir``
    is the imported package's folder, ``editable`` the folders of editable installs."""
    if allow_missing:
        return 'GIR_ALLOW_MISSING_KERNEL=1: the compiled attention kernel is not built here'
    root = Path(package_dir).resolve().parent
    if (root / 'package.xml').is_file() and root not in editable:
        return (f'the compiled attention kernel is not built in the source tree {root}, which this run imports '
                'directly (as `colcon test` does after a plain `colcon build`, which builds it into the install '
                'prefix); PYTHONSAFEPATH=1 colcon test tests the installed copy, `make setup` builds it in place')
    return None


def kernel_skip_reason():
    """None when the kernel imports (or is required); else the reason its tests skip."""
    try:
        importlib.import_module(KERNEL_MODULE)
        return None
    except ImportError:
        import garment_insertion_ros
        return missing_kernel_reason(Path(garment_insertion_ros.__file__).parent,
                                     os.environ.get('GIR_ALLOW_MISSING_KERNEL') == '1', editable_sources())


def import_kernel_or_skip():
    """The kernel module; skips the calling test module where ``kernel_skip_reason`` allows, else an
    ImportError that says how to build it."""
    try:
        return importlib.import_module(KERNEL_MODULE)
    except ImportError as error:
        reason = kernel_skip_reason()
        if reason:
            pytest.skip(reason, allow_module_level=True)
        raise ImportError(f'{KERNEL_MODULE} is not built ({error}): `make setup` builds it; a machine without a '
                          'C++ compiler may set GIR_ALLOW_MISSING_KERNEL=1 to skip its tests') from error
