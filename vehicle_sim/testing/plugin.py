"""The pytest plugin `vehicle_sim` (entry point group pytest11), loaded by pytest wherever
vehicle_sim is installed. Fixtures (docs/testing.md):

vehicle_sim_node(params_file=None, bag_name='run', namespace='', **overrides)
    starts vehicle_sim_node as a subprocess on the test's private ROS_DOMAIN_ID (LOCALHOST
    discovery), recording a bag, waits until it publishes, and returns a SimulatorProcess
    (.ros: the test's RosContext on that domain for controller nodes, .bag, .diagnostics,
    .stop()). Overrides use dotted names as keyword arguments via a dict:
    vehicle_sim_node(overrides={'simulation.sync': 'lockstep'}). At teardown: SIGINT; the bag
    is deleted when the test passed and kept (path printed) when it failed.
vehicle_sim_inprocess(...)
    the same node class in the test process (same signature), for tests that want the Session.
vehicle_sim_ros
    the test's RosContext on its private domain (shared by the two fixtures above).

Options: --vehicle-sim-keep-bags DIR (where failed tests' bags go, default vehicle_sim_bags),
--vehicle-sim-keep-all (keep every bag).
"""
from __future__ import annotations

import pathlib
import shutil

import pytest

from .sim import InProcessSimulator, RosContext, SimulatorProcess, private_domain

def default_params_file() -> pathlib.Path:
    """config/default.yaml of vehicle_sim: the source tree's (editable install), else the one
    pip or colcon installed to <prefix>/share/vehicle_sim/config."""
    import sys
    candidates = [pathlib.Path(__file__).resolve().parents[2] / 'config' / 'default.yaml',
                  pathlib.Path(sys.prefix) / 'share' / 'vehicle_sim' / 'config' / 'default.yaml']
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(pathlib.Path(get_package_share_directory('vehicle_sim')) / 'config'
                          / 'default.yaml')
    except Exception:  # noqa: BLE001 - not in an ament workspace
        pass
    for path in candidates:
        if path.exists():
            return path
    raise FileNotFoundError('vehicle_sim config/default.yaml not found in '
                            + ', '.join(str(c) for c in candidates))


def pytest_addoption(parser):
    group = parser.getgroup('vehicle_sim')
    group.addoption('--vehicle-sim-keep-bags', default='vehicle_sim_bags',
                    help='directory for the bags of failed tests (default: vehicle_sim_bags)')
    group.addoption('--vehicle-sim-keep-all', action='store_true',
                    help='keep the bags of passed tests too')


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    setattr(item, f'_vehicle_sim_{report.when}', report)


def _failed(item) -> bool:
    return any(getattr(getattr(item, f'_vehicle_sim_{w}', None), 'failed', False)
               for w in ('setup', 'call'))


@pytest.fixture
def vehicle_sim_ros():
    lock = private_domain()
    ros = RosContext(lock.domain_id)
    yield ros
    ros.shutdown()
    lock.release()


def _factory(request, tmp_path_factory, ros, cls):
    started = []
    bag_dir = tmp_path_factory.mktemp('vehicle_sim')

    def start(params_file=None, bag_name='run', overrides=None, wait=True, **kwargs):
        sim = cls(ros, params_file or default_params_file(), bag_dir, overrides=overrides,
                  bag_name=bag_name, **kwargs)
        started.append(sim)
        if wait:
            sim.wait_until_publishing()
        return sim
    yield start
    for sim in started:
        sim.stop()
    keep_all = request.config.getoption('--vehicle-sim-keep-all')
    if _failed(request.node) or keep_all:
        dest = pathlib.Path(request.config.getoption('--vehicle-sim-keep-bags'))
        dest = dest / request.node.name.replace('/', '_')
        for sim in started:
            if sim.bag.exists():
                target = dest / sim.bag.name
                shutil.rmtree(target, ignore_errors=True)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copytree(sim.bag, target)
                log = getattr(sim, 'log_path', None)
                if log is not None and log.exists():
                    shutil.copy(log, target / 'vehicle_sim_node.log')
                request.node.add_report_section('teardown', 'vehicle_sim',
                                                f'bag kept: {target.resolve()}')
                print(f'\nvehicle_sim: bag kept: {target.resolve()}')
    shutil.rmtree(bag_dir, ignore_errors=True)


@pytest.fixture
def vehicle_sim_node(request, tmp_path_factory, vehicle_sim_ros):
    """Factory: start vehicle_sim_node subprocesses (see the module doc)."""
    yield from _factory(request, tmp_path_factory, vehicle_sim_ros, SimulatorProcess)


@pytest.fixture
def vehicle_sim_inprocess(request, tmp_path_factory, vehicle_sim_ros):
    """Factory: VehicleSimNode in the test process (see the module doc)."""
    yield from _factory(request, tmp_path_factory, vehicle_sim_ros, InProcessSimulator)
