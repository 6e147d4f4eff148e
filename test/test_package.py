"""The package as colcon and pip see it: console scripts, package.xml, setup.cfg/setup.py, data files."""
import ast
import configparser
import importlib
import os
import runpy
import sys
import xml.etree.ElementTree as ElementTree
from importlib.metadata import entry_points
from pathlib import Path

import pytest
import yaml

from helpers.processes import executable

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = 'garment_insertion_ros'
CONSOLE_SCRIPTS = ('garment-insertion', 'perception_node', 'dynamics_node', 'mpc_node', 'fake_robot_node',
                   'bag_player_node', 'arm_bridge_node')


@pytest.mark.parametrize('name', CONSOLE_SCRIPTS)
def test_console_script_is_installed_where_the_tests_start_it(name):
    """In a sourced colcon workspace <prefix>/lib/garment_insertion_ros/ (as `ros2 run` finds it), else
    the venv's bin/."""
    script = executable(name)
    assert script.is_file(), f'{script} missing: run `make setup` (or `colcon build`)'
    assert os.access(script, os.X_OK)


@pytest.mark.parametrize('name', CONSOLE_SCRIPTS)
def test_console_script_target_exists(name):
    """The script's module:function resolves (a script whose module is missing fails only when run)."""
    matches = [ep for ep in entry_points(group='console_scripts') if ep.name == name]
    assert matches, f'no console_scripts entry point {name!r} (is the package installed?)'
    module_name, _, attribute = matches[0].value.partition(':')
    assert module_name.startswith(PACKAGE + '.')
    assert callable(getattr(importlib.import_module(module_name), attribute))


def test_cli_offers_record_and_play():
    from garment_insertion_ros.cli import build_parser
    help_text = build_parser().format_help()
    assert 'record' in help_text and 'play' in help_text
    args = build_parser().parse_args(['play', 'some_bag', '--rate', '2', '--loop', '--topics', '/a',
                                      '--camera-pose-from-tf', 'base', 'camera_color_optical_frame'])
    assert (args.bag, args.rate, args.loop, args.topics) == ('some_bag', 2.0, True, ['/a'])
    assert args.camera_pose_from_tf == ['base', 'camera_color_optical_frame']
    args = build_parser().parse_args(['record', '--out', 'b', '--topics', '/a', '/b', '--storage', 'sqlite3'])
    assert (args.out, args.topics, args.storage, args.duration) == ('b', ['/a', '/b'], 'sqlite3', None)



def test_evaluate_control_does_not_write_over_the_shipped_tables_by_default(tmp_path, monkeypatch):
    """Run from the source tree without --out, an evaluation goes to ./evaluation, never to results/control
    (the README's Table I)."""
    from garment_insertion_ros.cli import build_parser
    monkeypatch.chdir(ROOT)
    args = build_parser().parse_args(['evaluate-control', '--scenarios', 'gown_head', '--json', str(tmp_path / 'r.json')])
    shipped = (ROOT / 'results' / 'control').resolve()
    out = Path(args.out).resolve()
    assert out != shipped and shipped not in out.parents

def test_package_xml_is_format_3_with_the_runtime_depends():
    root = ElementTree.parse(ROOT / 'package.xml').getroot()
    assert root.tag == 'package' and root.get('format') == '3'
    assert root.findtext('name') == PACKAGE
    exec_depends = {e.text for e in root.findall('exec_depend')}
    assert {'rclpy', 'std_msgs', 'sensor_msgs', 'geometry_msgs', 'visualization_msgs', 'std_srvs'} <= exec_depends
    assert 'python3-pytest' in {e.text for e in root.findall('test_depend')}
    assert root.find('export').findtext('build_type') == 'ament_python'


# Imported Python libraries that are not ROS packages: their rosdep key, or None where rosdep has none and
# requirements.txt installs them (package.xml says so in a comment).
PYTHON_LIBRARY_KEYS = {
    'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'cv2': 'python3-opencv',
    'matplotlib': 'python3-matplotlib', 'open3d': 'python3-open3d-pip', 'pybullet': 'python3-pybullet-pip',
    'torch': None, 'rosbags': None, 'setuptools': 'python3-setuptools',
    'pytest': 'python3-pytest', 'hypothesis': 'python3-hypothesis',
}
TEST_HELPER_MODULES = {'helpers', 'node_fixtures', 'control_fixtures', 'conftest'}


def imported_top_level_modules(paths):
    """Top-level names of every absolute import in ``paths`` (function-level imports included)."""
    names = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                names.update(alias.name.split('.')[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split('.')[0])
    return names - set(sys.stdlib_module_names) - {PACKAGE} - TEST_HELPER_MODULES


def required_keys(modules):
    """The package.xml key of each module: its rosdep key, or its own name for a ROS package."""
    return {PYTHON_LIBRARY_KEYS.get(name, name) for name in modules if PYTHON_LIBRARY_KEYS.get(name, name)}


def declared(*tags):
    root = ElementTree.parse(ROOT / 'package.xml').getroot()
    return {e.text.strip() for tag in tags for e in root.findall(tag)}


def test_package_xml_declares_every_package_the_code_and_the_launch_file_import():
    """A ROS package (any import that is neither the standard library nor a known Python library) or a
    library with a rosdep key that is imported but not declared would be missing after `rosdep install`."""
    sources = sorted((ROOT / PACKAGE).rglob('*.py')) + sorted((ROOT / 'launch').glob('*.py'))
    modules = imported_top_level_modules(sources)
    assert {'rclpy', 'launch', 'launch_ros', 'ament_index_python', 'numpy'} <= modules  # the scan sees them
    missing = required_keys(modules) - declared('exec_depend', 'depend')
    assert not missing, f'imported but not declared as exec_depend in package.xml: {sorted(missing)}'


def test_package_xml_declares_what_the_tests_import():
    modules = imported_top_level_modules(sorted((ROOT / 'test').rglob('*.py')))
    assert {'pytest', 'hypothesis'} <= modules
    missing = required_keys(modules) - declared('exec_depend', 'depend', 'build_depend', 'test_depend')
    assert not missing, f'imported by the tests but not declared in package.xml: {sorted(missing)}'


def test_package_xml_keys_have_no_duplicates():
    root = ElementTree.parse(ROOT / 'package.xml').getroot()
    keys = [e.text.strip() for e in root if e.tag.endswith('depend')]
    assert len(keys) == len(set(keys)), sorted(k for k in keys if keys.count(k) > 1)


def test_setup_cfg_puts_executables_where_ros2_run_looks():
    config = configparser.ConfigParser()
    config.read(ROOT / 'setup.cfg')
    assert config['develop']['script_dir'] == f'$base/lib/{PACKAGE}'
    assert config['install']['install_scripts'] == f'$base/lib/{PACKAGE}'


def _setup_kwargs(monkeypatch):
    """The keyword arguments setup.py passes to setuptools.setup, without building anything."""
    import setuptools
    captured = {}
    monkeypatch.setattr(setuptools, 'setup', lambda **kwargs: captured.update(kwargs))
    monkeypatch.chdir(ROOT)
    runpy.run_path(str(ROOT / 'setup.py'), run_name='__main__')
    return captured


def test_setup_py_installs_the_marker_package_xml_and_config(monkeypatch):
    data_files = {dest: set(files) for dest, files in _setup_kwargs(monkeypatch)['data_files']}
    assert (ROOT / 'resource' / PACKAGE).is_file()
    assert f'resource/{PACKAGE}' in data_files['share/ament_index/resource_index/packages']
    assert 'package.xml' in data_files[f'share/{PACKAGE}']
    installed = set().union(*data_files.values())
    for config_file in (ROOT / 'config').glob('*.yaml'):
        assert str(config_file.relative_to(ROOT)) in installed, f'{config_file.name} is not installed'


def test_setup_py_console_scripts_match_the_documented_ones(monkeypatch):
    scripts = _setup_kwargs(monkeypatch)['entry_points']['console_scripts']
    assert {line.split('=')[0].strip() for line in scripts} >= set(CONSOLE_SCRIPTS)


@pytest.mark.parametrize('path', sorted((ROOT / 'config').glob('*_node.yaml')), ids=lambda p: p.name)
def test_node_config_files_are_ros_parameters_files(path):
    document = yaml.safe_load(path.read_text())
    assert isinstance(document, dict) and document, f'{path.name} is empty'
    for node_name, section in document.items():
        assert isinstance(section, dict) and 'ros__parameters' in section, \
            f"{path.name}: '{node_name}' needs a 'ros__parameters:' mapping"
