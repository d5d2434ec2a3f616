"""One /clock owner by default, shipped configs for any
node name.

Expected (the issue): the README's second car (`-r __ns:=/car2`, no publish_clock given) does
not publish /clock; it does when told (-p publish_clock:=true); the car in the root namespace
keeps publishing it. The shipped configs use `/**:`, so `-r __node:=sim1` gets their parameters.
"""
from __future__ import annotations


import pytest

from conftest import CONFIG, wait_for

rclpy = pytest.importorskip('rclpy')
from std_msgs.msg import Float64  # noqa: E402

from test_node_subprocess import EXE, start, stop  # noqa: E402
from vehicle_sim.ros.node import VehicleSimNode  # noqa: E402

DEFAULT = str(CONFIG / 'default.yaml')


@pytest.mark.parametrize('args, clock', [
    ([], True),
    (['-r', '__ns:=/car2'], False),
    (['-r', '__ns:=/car2', '-p', 'publish_clock:=true'], True),
    (['-p', 'publish_clock:=false'], False),
    (['-r', '__node:=sim1', '-r', '__ns:=/car3'], False)])
def test_publish_clock_default_depends_on_namespace(ros, args, clock):
    node = VehicleSimNode(context=ros.context,
                          cli_args=['--ros-args', '--params-file', DEFAULT, *args])
    try:
        assert node.params.node.publish_clock is clock
        assert ('clock' in node._pubs) is clock
        assert node.params.vehicle.mass == 1700.0          # the /** section applied
    finally:
        node.destroy_node()


@pytest.mark.skipif(not EXE.exists(), reason='vehicle_sim_node not installed')
def test_readme_second_car_leaves_the_clock_to_the_first(ros):
    first = start('-p', 'real_time_factor:=0.0')
    second = start('-p', 'real_time_factor:=0.0', '-r', '__node:=sim1', '-r', '__ns:=/car2',
                   params_file=CONFIG / 'power_assist.yaml')
    try:
        probe = ros.probe('probe_clock', {'/car2/yaw_rate': Float64, '/yaw_rate': Float64})
        wait_for(lambda: probe.count['/car2/yaw_rate'] and probe.count['/yaw_rate'], 60)

        def publishes(name, ns):
            try:
                return {t for t, _ in probe.node.get_publisher_names_and_types_by_node(name, ns)}
            except Exception:          # rclpy: the node is not in the graph yet
                return set()

        def clock_owners():
            infos = probe.node.get_publishers_info_by_topic('/clock')
            return sorted(f'{i.node_namespace.rstrip("/")}/{i.node_name}' for i in infos)
        # a node's publishers reach the graph together (its entities info), so once the second
        # car's yaw_rate publisher is listed, a /clock publisher of it would be too
        wait_for(lambda: '/car2/yaw_rate' in publishes('sim1', '/car2')
                 and '/yaw_rate' in publishes('vehicle_sim', '/') and clock_owners(), 60)
        assert '/clock' not in publishes('sim1', '/car2')
        assert '/clock' in publishes('vehicle_sim', '/')
        assert clock_owners() == ['/vehicle_sim'], clock_owners()
        ros.remove(probe.node)
    finally:
        results = [stop(p) for p in (first, second)]
    assert all(code == 0 for code, _ in results), results


@pytest.mark.skipif(not EXE.exists(), reason='vehicle_sim_node not installed')
@pytest.mark.parametrize('flag', ['--help', '-h'])
def test_help_prints_usage_and_exits_0(flag):
    import subprocess
    r = subprocess.run([str(EXE), flag], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.startswith('usage: vehicle_sim_node'), r
    assert '--params-file' in r.stdout and r.stderr == ''
