"""The package as a ROS user gets it from `colcon build` (plain or --symlink-install) in a sourced
workspace: found through the ament index, its executables in <prefix>/lib/garment_insertion_ros/ (where
`ros2 run` looks), every node starting from there and reading its own installed files.

`make colcon-test` runs these with GIR_REQUIRE_COLCON_INSTALL=1, so a package missing from the ament index
fails them there; elsewhere (`make test` in the venv) they skip.
"""
import ast
import importlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from garment_insertion_ros.ros.paths import PACKAGE_NAME, installed_prefix
from helpers.polling import wait_until

pytestmark = pytest.mark.colcon_install

ROOT = Path(__file__).resolve().parents[1]


def console_scripts():
    """{executable: 'module:function'} from setup.py's console_scripts, read without running setup.py."""
    for node in ast.walk(ast.parse((ROOT / 'setup.py').read_text())):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    return dict(tuple(part.strip() for part in ast.literal_eval(entry).split('='))
                                for entry in value.elts)
    raise AssertionError('setup.py declares no console_scripts')


EXECUTABLES = tuple(console_scripts())
# Every node executable (a module in nodes/ with the same name): all of them are started below.
NODE_MODULES = tuple(name for name, target in console_scripts().items()
                     if target == f'{PACKAGE_NAME}.nodes.{name}:main')
REASK_S = 5.0     # a parameter request unanswered this long is sent again


@pytest.fixture(scope='module')
def prefix():
    found = installed_prefix()
    if found is None:
        message = (f'{PACKAGE_NAME} is not in the ament index (AMENT_PREFIX_PATH='
                   f"{os.environ.get('AMENT_PREFIX_PATH', '')!r}): source a colcon install, as `make colcon-test` does")
        if os.environ.get('GIR_REQUIRE_COLCON_INSTALL') == '1':
            pytest.fail(message)
        pytest.skip(message)
    return found


def site_packages(prefix):
    return prefix / 'lib' / f'python{sys.version_info.major}.{sys.version_info.minor}' / 'site-packages'


def is_symlink_install(prefix):
    """A plain install copies the package into site-packages; --symlink-install leaves an egg-link there
    and puts the build folder (symlinks into the source) on PYTHONPATH."""
    return not (site_packages(prefix) / PACKAGE_NAME).is_dir()


def launch_file_executables(path):
    """The ``executable=`` of every Node(...) in a launch file, read without importing launch."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call) and getattr(node.func, 'id', None) == 'Node':
            names.update(k.value.value for k in node.keywords
                         if k.arg == 'executable' and isinstance(k.value, ast.Constant))
    return names


def test_the_install_has_the_executables_the_launch_file_and_the_shipped_files(prefix):
    assert {'perception_node', 'dynamics_node', 'mpc_node', 'fake_robot_node', 'bag_player_node'} <= set(NODE_MODULES)
    lib = prefix / 'lib' / PACKAGE_NAME
    for name in EXECUTABLES:
        assert os.access(lib / name, os.X_OK), f'{lib / name} is missing or not executable (ros2 run looks there)'
    share = prefix / 'share' / PACKAGE_NAME
    launch_file = share / 'launch' / 'garment_insertion.launch.py'
    assert launch_file.is_file()
    named = launch_file_executables(launch_file)
    assert named and named <= set(EXECUTABLES), named
    assert (share / 'package.xml').is_file()
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE_NAME).is_file()
    for config in (ROOT / 'config').rglob('*.yaml'):
        assert (share / config.relative_to(ROOT)).is_file(), f'{config.relative_to(ROOT)} is not installed'
    assert (share / 'bags' / 'gown_head' / 'metadata.yaml').is_file()
    cli = subprocess.run([lib / 'garment-insertion', '--help'], capture_output=True, text=True, timeout=120,
                         cwd='/')
    assert cli.returncode == 0 and 'demo' in cli.stdout, cli.stderr


def test_the_installed_package_reads_its_own_files(prefix, tmp_path):
    """Run from a folder with no source tree in it, as a node started by `ros2 run` is."""
    code = ('import garment_insertion_ros.ros.paths as p\n'
            'from garment_insertion_ros.perception.config import default_config_path\n'
            'from garment_insertion_ros.sim.scene import scene_directories\n'
            'print(p.__file__); print(default_config_path()); print(scene_directories()[0])\n')
    env = dict(os.environ)
    env.pop('PYTHONSAFEPATH', None)
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, cwd=tmp_path, env=env,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    module, perception_yaml, scenes = (Path(line) for line in done.stdout.split())
    if is_symlink_install(prefix):
        source = module.resolve().parents[2]          # the build folder's package is a symlink into src/
        assert (source / 'package.xml').is_file(), module
        assert perception_yaml == source / 'config' / 'perception.yaml'
    else:
        assert module.is_relative_to(site_packages(prefix)), module
        share = prefix / 'share' / PACKAGE_NAME
        assert perception_yaml == share / 'config' / 'perception.yaml'
        assert scenes == share / 'config' / 'scenes'


@pytest.mark.integration
def test_every_node_starts_from_the_install_prefix_and_stops_on_ctrl_c(prefix, processes, ros_node, tmp_path):
    """`ros2 run garment_insertion_ros <node>` is <prefix>/lib/garment_insertion_ros/<node>: each starts with
    its installed default parameters, answers on its parameter service (so it is spinning: set-up done,
    as `ros2 param list` sees it) and exits 0 on SIGINT."""
    from rcl_interfaces.srv import ListParameters

    bag = prefix / 'share' / PACKAGE_NAME / 'bags' / 'gown_head'
    arguments = {'bag_player_node': ['--ros-args', '-p', f'bag:={bag}', '-p', 'loop:=true']}
    names = {module: getattr(importlib.import_module(f'{PACKAGE_NAME}.nodes.{module}'), 'NODE_NAME', module)
             for module in NODE_MODULES}
    started = {module: processes.command(prefix / 'lib' / PACKAGE_NAME / module, *arguments.get(module, []),
                                         cwd=tmp_path)
               for module in NODE_MODULES}
    observer = ros_node('install_check')
    clients = {module: observer.create_client(ListParameters, f'/{name}/list_parameters')
               for module, name in names.items()}
    pending, asked_s = {}, {}

    def all_spinning():
        for module, process in started.items():
            assert process.popen.poll() is None, f'{module} exited ({process.popen.poll()}):\n{process.output}'
            # service_is_ready() sees the request's path only: a reply sent before its path is matched is lost,
            # so a request unanswered for REASK_S is sent again
            unanswered = module in pending and not pending[module].done() and \
                time.monotonic() - asked_s[module] > REASK_S
            if (module not in pending or unanswered) and clients[module].service_is_ready():
                pending[module] = clients[module].call_async(ListParameters.Request())
                asked_s[module] = time.monotonic()
        return len(pending) == len(started) and all(future.done() for future in pending.values())
    try:
        wait_until(all_spinning, timeout_s=180, interval_s=0.2, message='every node spinning')
    except AssertionError as timeout:
        silent = sorted(m for m in started if m not in pending or not pending[m].done())
        raise AssertionError(f'{timeout}; no parameter service answer from {silent}:\n' + '\n'.join(
            f'--- {m}:\n{started[m].output[-2000:]}' for m in silent)) from None
    for module, future in pending.items():
        assert future.result().result.names, f'{module} declares no parameters'
    codes = {module: process.stop(signal.SIGINT, timeout_s=60) for module, process in started.items()}
    assert codes == dict.fromkeys(NODE_MODULES, 0), {m: started[m].output[-3000:] for m in codes if codes[m]}
