"""The one lookup for shipped files (ros/paths.py) and the config loaders that use it, in each layout the
package is run from: a checkout (or pip editable install), a colcon install found through the ament index,
an install prefix without a sourced workspace, and colcon's --symlink-install build folder."""
import importlib.util
import shutil
from pathlib import Path

import pytest

from garment_insertion_ros.ros import paths

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = 'garment_insertion_ros'


def make_install_prefix(prefix, files=()):
    """A colcon-style install prefix: the ament index marker and share/<package>/<file> for each file
    (copied from the checkout when it has it, else written empty)."""
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    (index / PACKAGE).write_text('')
    share = prefix / 'share' / PACKAGE
    share.mkdir(parents=True)
    for relative in files:
        target = share / relative
        target.parent.mkdir(parents=True, exist_ok=True)
        source = ROOT / relative
        if source.is_dir():
            shutil.copytree(source, target)
        elif source.is_file():
            shutil.copyfile(source, target)
        else:
            target.write_text('{}\n')
    return share


@pytest.fixture
def no_checkout(monkeypatch, tmp_path):
    """The module as if imported from an install, not from this checkout (no AMENT_PREFIX_PATH yet)."""
    monkeypatch.setattr(paths, '_SOURCE_ROOT', tmp_path / 'not_a_checkout')
    monkeypatch.setattr(paths, '_MODULE_FILE', tmp_path / 'elsewhere' / PACKAGE / 'ros' / 'paths.py')
    monkeypatch.setattr('sys.prefix', str(tmp_path / 'empty_prefix'))
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)


def own_root():
    """Where the imported package's files are: this checkout, or (a colcon install imported instead, as
    `make colcon-test` does) that install's share folder."""
    return ROOT if paths._source_tree() == ROOT else paths._own_install_share()


@pytest.mark.parametrize('relative', ['config/perception.yaml', 'config/scenes', 'bags/gown_head',
                                      'launch/garment_insertion.launch.py', 'package.xml'])
def test_the_running_package_serves_every_kind_of_shipped_file(relative):
    assert paths.package_file(relative) == own_root() / relative
    assert (own_root() / relative).exists()


def test_a_file_only_the_install_prefix_has_is_found_through_the_ament_index(tmp_path, monkeypatch):
    own = own_root()
    share = make_install_prefix(tmp_path / 'install', ['config/only_installed.yaml', 'config/perception.yaml'])
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path / 'install'))
    assert paths.package_file('config/only_installed.yaml') == share / 'config' / 'only_installed.yaml'
    assert paths.config_file('only_installed') == share / 'config' / 'only_installed.yaml'
    # The files of the code being run win over another prefix's copy.
    assert paths.config_file('perception') == own / 'config' / 'perception.yaml'


def test_a_missing_file_names_every_place_looked_in(tmp_path, monkeypatch):
    make_install_prefix(tmp_path / 'install')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path / 'install'))
    with pytest.raises(FileNotFoundError) as error:
        paths.config_file('no_such_node')
    message = str(error.value)
    assert 'config/no_such_node.yaml' in message and str(paths._SOURCE_ROOT) in message
    assert str(tmp_path / 'install') in message
    with pytest.raises(ValueError, match='relative'):
        paths.package_file('/etc/passwd')


def test_every_config_loader_reads_the_installed_copy_when_there_is_no_checkout(tmp_path, monkeypatch, no_checkout):
    """The failure this lookup replaced: perception's loader did not ask the ament index, so perception_node
    stopped at start after a plain `colcon build`."""
    from garment_insertion_ros.control.config import default_config_path as control_config
    from garment_insertion_ros.dynamics.config import default_config_path as dynamics_config
    from garment_insertion_ros.dynamics.config import load_config
    from garment_insertion_ros.perception.config import PerceptionConfig
    from garment_insertion_ros.perception.config import default_config_path as perception_config
    from garment_insertion_ros.sim.scene import available_scenes, load_scene, scene_directories

    share = make_install_prefix(tmp_path / 'install', ['config/perception.yaml', 'config/control.yaml',
                                                       'config/dynamics.yaml', 'config/scenes'])
    with pytest.raises(FileNotFoundError):
        perception_config()
    assert available_scenes() == []
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path / 'install'))
    assert Path(perception_config()) == share / 'config' / 'perception.yaml'
    assert Path(control_config()) == share / 'config' / 'control.yaml'
    assert Path(dynamics_config()) == share / 'config' / 'dynamics.yaml'
    assert scene_directories() == [str(share / 'config' / 'scenes')]
    assert 'gown_head' in available_scenes()
    assert load_scene('gown_head').name == 'gown_head'
    assert PerceptionConfig.from_yaml() == PerceptionConfig.from_yaml(str(ROOT / 'config' / 'perception.yaml'))
    assert load_config()['graph']


def test_an_install_prefix_serves_its_own_files_without_a_sourced_workspace(tmp_path, monkeypatch, no_checkout):
    """A node started by its full path <prefix>/lib/<package>/<exe> with only PYTHONPATH set reads the
    share/ folder of the prefix its modules came from."""
    share = make_install_prefix(tmp_path / 'install', ['config/perception.yaml'])
    module = tmp_path / 'install' / 'lib' / 'python3.11' / 'site-packages' / PACKAGE / 'ros' / 'paths.py'
    monkeypatch.setattr(paths, '_MODULE_FILE', module)
    assert paths.config_file('perception') == share / 'config' / 'perception.yaml'


def test_a_plain_pip_install_serves_the_files_it_put_under_sys_prefix(tmp_path, monkeypatch, no_checkout):
    venv = tmp_path / 'venv'
    share = venv / 'share' / PACKAGE / 'config'
    share.mkdir(parents=True)
    (share / 'x.yaml').write_text('{}\n')
    monkeypatch.setattr('sys.prefix', str(venv))
    assert paths.config_dir() == share
    assert paths.config_file('x') == share / 'x.yaml'
    with pytest.raises(FileNotFoundError, match='does not exist'):
        paths.config_file('missing')


def test_a_symlink_install_build_folder_resolves_to_the_checkout(tmp_path):
    """colcon build --symlink-install imports the package from build/<pkg>/<pkg>, a symlink into src/:
    the module's resolved location is the source checkout, whose files are then served."""
    source = tmp_path / 'ws' / 'src' / PACKAGE
    (source / PACKAGE / 'ros').mkdir(parents=True)
    (source / 'package.xml').write_text('<package/>')
    (source / 'config').mkdir()
    (source / 'config' / 'perception.yaml').write_text('{}\n')
    shutil.copyfile(Path(paths.__file__), source / PACKAGE / 'ros' / 'paths.py')
    build = tmp_path / 'ws' / 'build' / PACKAGE
    build.mkdir(parents=True)
    (build / PACKAGE).symlink_to(source / PACKAGE, target_is_directory=True)

    spec = importlib.util.spec_from_file_location('symlinked_paths', build / PACKAGE / 'ros' / 'paths.py')
    symlinked = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(symlinked)
    assert symlinked.config_file('perception') == source / 'config' / 'perception.yaml'
