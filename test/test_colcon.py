"""colcon (from PyPI) builds the package, installing what `ros2 run` needs; the installed node runs.

The sources are copied to a temp directory first, so build/, install/ and log/ never land in the
repository. The expected executables are read from setup.py's console_scripts (with ast, not by
running it) and the expected config files from config/.
"""
import ast
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

from conftest import RosRunner, wait_for

pytestmark = pytest.mark.slow          # a colcon build of the package first
ROOT = pathlib.Path(__file__).resolve().parents[1]
COLCON = pathlib.Path(sys.executable).parent / 'colcon'
NOT_SOURCES = ('.git', '.venv', 'build', 'install', 'log', 'bags', '.pytest_cache', '.hypothesis')
# (at the top only: vehicle_sim/bags is source. Left out, the installed node still ran, with the
# checkout's vehicle_sim.bags, through the editable install's import finder.)
EVERYWHERE = shutil.ignore_patterns('__pycache__', '*.egg-info')


def not_sources(folder: str, names: list[str]) -> set[str]:
    top = {n for n in names if n in NOT_SOURCES} if pathlib.Path(folder) == ROOT else set()
    return top | EVERYWHERE(folder, names)


def console_scripts() -> dict[str, str]:
    """name -> 'module:function' from setup.py's entry_points."""
    tree = ast.parse((ROOT / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    return dict(line.replace(' ', '').split('=')
                                for line in ast.literal_eval(value))
    raise AssertionError('setup.py has no console_scripts')


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    """colcon build of a copy of the sources; returns the install base. setup.py's install hook
    compiles the node's kernels into the install tree (~40 s of CPU; minutes under load)."""
    work = tmp_path_factory.mktemp('colcon')
    src = work / 'src' / 'vehicle_sim'
    shutil.copytree(ROOT, src, ignore=not_sources)
    result = subprocess.run(
        [str(COLCON), '--log-base', str(work / 'log'), 'build', '--base-paths', str(work / 'src'),
         '--build-base', str(work / 'build'), '--install-base', str(work / 'install')],
        cwd=work, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stdout + result.stderr
    return work / 'install'


def sourced_env(install: pathlib.Path) -> dict[str, str]:
    """The environment after `. install/local_setup.sh`, as a colcon user gets it."""
    out = subprocess.run(['bash', '-c', f'. "{install}/local_setup.sh" && env -0'],
                         capture_output=True, check=True).stdout.decode()
    return dict(item.split('=', 1) for item in out.split('\0') if '=' in item)


def test_install_tree_has_what_ros2_run_needs(install):
    prefix = install / 'vehicle_sim'
    for name in console_scripts():
        exe = prefix / 'lib' / 'vehicle_sim' / name
        assert exe.is_file() and os.access(exe, os.X_OK), exe
    assert (prefix / 'share/ament_index/resource_index/packages/vehicle_sim').is_file()
    assert (prefix / 'share/vehicle_sim/package.xml').read_text() == \
        (ROOT / 'package.xml').read_text()
    configs = sorted(p.name for p in (ROOT / 'config').glob('*.yaml'))
    assert configs and sorted(p.name for p in (prefix / 'share/vehicle_sim/config').glob(
        '*.yaml')) == configs
    assert (prefix / 'share/vehicle_sim/launch/vehicle_sim.launch.py').read_text() == \
        (ROOT / 'launch/vehicle_sim.launch.py').read_text()


def test_sourced_environment_finds_the_installed_package(install):
    env = sourced_env(install)
    prefix = str(install / 'vehicle_sim')
    assert prefix in env['AMENT_PREFIX_PATH'].split(os.pathsep)
    where = subprocess.run([sys.executable, '-c',
                            'import vehicle_sim; print(vehicle_sim.__file__)'],
                           env=env, cwd=install, capture_output=True, text=True,
                           check=True).stdout
    assert where.startswith(prefix), where
    result = subprocess.run([str(install / 'vehicle_sim/lib/vehicle_sim/vehicle_sim_maneuver'),
                             'step_steer', '--help'], env=env, cwd=install, capture_output=True,
                            text=True)
    assert result.returncode == 0 and '--amplitude-deg' in result.stdout, result.stderr


def site_packages(install: pathlib.Path) -> pathlib.Path:
    return install / 'vehicle_sim/lib' / f'python{sys.version_info[0]}.' \
        f'{sys.version_info[1]}' / 'site-packages/vehicle_sim'


def test_build_compiled_the_kernels_into_the_install_tree(install):
    """The install's own numba cache: the node's kernels, stamped for the installed sources."""
    cached = subprocess.run([sys.executable, '-c', 'import sys; sys.path.insert(0, sys.argv[1]); '
                             'import vehicle_sim; from vehicle_sim.installation import kernels; '
                             'print(vehicle_sim.__file__, kernels.node_kernels_cached(), '
                             '*kernels.cache_dirs())', str(site_packages(install).parent)],
                            capture_output=True, text=True, check=True).stdout.split()
    assert cached[0].startswith(str(site_packages(install))), cached
    assert cached[1] == 'True', cached
    assert all(d.startswith(str(site_packages(install))) for d in cached[2:]), cached
    assert list((site_packages(install) / 'model/__pycache__').glob('*.nbi'))


def test_installed_node_publishes(install):
    """As `ros2 run vehicle_sim vehicle_sim_node` (no params file): the installed default car,
    its kernels loaded from the build's cache (no compile said at the start)."""
    from std_msgs.msg import Float64

    env = sourced_env(install)
    for key in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE'):
        env[key] = os.environ[key]          # conftest's isolation, for the node too
    share = install / 'vehicle_sim/share/vehicle_sim'
    node = subprocess.Popen(
        [str(install / 'vehicle_sim/lib/vehicle_sim/vehicle_sim_node'), '--ros-args',
         '-p', 'real_time_factor:=0.0'],
        env=env, cwd=install, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ros = RosRunner()
    try:
        probe = ros.probe('colcon_probe', {'yaw_rate': Float64, 'steering_wheel_angle': Float64})
        wait_for(lambda: probe.count['yaw_rate'] >= 10 and probe.count['steering_wheel_angle'],
                 timeout=30)
    finally:
        ros.shutdown()
        node.terminate()          # SIGTERM: a clean shutdown
        try:
            rc = node.wait(timeout=20)
        except subprocess.TimeoutExpired:
            node.kill()
            raise
    log = node.stdout.read()
    assert rc == 0, log
    assert f'no --params-file given: the default car, {share / "config/default.yaml"}' in log, log
    assert 'compiling' not in log, log
