"""A dump of the running node loads back unchanged, and the boost curve
can be changed with the ordinary parameter services.

No ros2cli here: the dump is built the way `ros2 param dump` builds it (get_parameters of every
listed name, rclpy values, nested by the dots of the names, yaml.dump), and `ros2 param load` IS
rclpy's AsyncParameterClient.load_parameter_file (ros2param calls exactly that), which types an
empty list as BYTE_ARRAY. At start-up the dump is given to the node as rcl parses
`--params-file` (the node's cli_args). Expectations are the issue's: every result successful,
every parameter value unchanged after the round trip.
"""
from __future__ import annotations

import pytest
import yaml

from conftest import wait_for

rclpy = pytest.importorskip('rclpy')
from rclpy.parameter import Parameter, parameter_value_to_python  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402

from test_node import overrides  # noqa: E402
from vehicle_sim.ros.node import VehicleSimNode  # noqa: E402

BOOST = {'steering.boost_torque': [0.0, 1.0, 3.0, 6.0],
         'steering.boost_assist': [0.0, 0.5, 4.0, 15.0]}


def _call(future, timeout=20.0):
    wait_for(future.done, timeout)
    return future.result()


@pytest.fixture
def running(ros):
    node = VehicleSimNode(context=ros.context, parameter_overrides=overrides(
        **{'steering.model': 'complex'}))
    ros.add(node)
    client_node = rclpy.create_node('param_client', context=ros.context)
    ros.add(client_node)
    client = AsyncParameterClient(client_node, '/vehicle_sim')
    assert client.wait_for_services(timeout_sec=20)
    node.start()
    yield node, client
    node.stop()
    ros.remove(node)
    ros.remove(client_node)


def _dump(client, path) -> dict:
    """What `ros2 param dump /vehicle_sim > path` writes; returns name -> value."""
    names = sorted(_call(client.list_parameters()).result.names)
    values = [parameter_value_to_python(v) for v in _call(client.get_parameters(names)).values]
    tree: dict = {}
    for name, value in zip(names, values):
        *groups, leaf = name.split('.')
        d = tree
        for g in groups:
            d = d.setdefault(g, {})
        d[leaf] = list(value) if not isinstance(value, (str, bool, int, float)) else value
    path.write_text(yaml.dump({'/vehicle_sim': {'ros__parameters': tree}},
                              default_flow_style=False))
    return dict(zip(names, values))


def _plain(values: dict) -> dict:
    return {k: list(v) if not isinstance(v, (str, bool, int, float)) else v
            for k, v in values.items()}


def test_dump_then_load_at_run_time_is_no_error_and_no_change(running, tmp_path):
    node, client = running
    before = _dump(client, tmp_path / 'dump.yaml')
    assert before['steering.boost_torque'] == [] and 'record' in before
    results = _call(client.load_parameter_file(str(tmp_path / 'dump.yaml'))).results
    sent = list(yaml.safe_load((tmp_path / 'dump.yaml').read_text()).values())
    assert len(results) >= len(before) - 1 and sent
    failed = [r.reason for r in results if not r.successful]
    assert failed == []                         # start-up-only and read-only ones included
    after = _dump(client, tmp_path / 'dump2.yaml')
    assert _plain(after) == _plain(before)
    assert node.session.param_changes == 0      # nothing changed, so nothing was re-applied
    # a real change of a start-up-only parameter is still refused, naming it
    res = node.set_parameters([Parameter('record_dir', value='elsewhere')])[0]
    assert not res.successful and 'record_dir' in res.reason and 'startup' in res.reason


def test_dump_given_at_start_up_builds_the_same_node(running, ros, tmp_path):
    node, client = running
    before = _dump(client, tmp_path / 'dump.yaml')
    second = VehicleSimNode(context=ros.context, cli_args=[
        '--ros-args', '--params-file',
        str(tmp_path / 'dump.yaml')])
    try:
        copy = {p.name: p.value for p in second._parameters.values()}
        assert _plain(copy) == _plain(before)
        assert second.params == node.params
    finally:
        second.destroy_node()


def test_boost_curve_by_load_of_both_lists(running, tmp_path):
    node, client = running
    f = tmp_path / 'boost.yaml'
    f.write_text(yaml.dump({'/**': {'ros__parameters': {'steering': {
        'boost_torque': BOOST['steering.boost_torque'],
        'boost_assist': BOOST['steering.boost_assist']}}}}))
    results = _call(client.load_parameter_file(str(f), use_wildcard=True)).results
    assert [r.successful for r in results] == [True, True], [r.reason for r in results]
    wait_for(lambda: node.session.params.steering.boost_torque == (0.0, 1.0, 3.0, 6.0), 10)
    assert node.session.params.steering.boost_assist == (0.0, 0.5, 4.0, 15.0)
    assert node.session.param_changes == 1      # applied as one change
    assert node.session.held_curve_lists == {}


def test_boost_curve_by_two_sets_and_a_bad_pair_rejected(running):
    node, client = running
    name_t, name_a = 'steering.boost_torque', 'steering.boost_assist'
    res = _call(client.set_parameters([Parameter(name_t, value=[0.0, 2.0, 5.0])])).results[0]
    assert res.successful, res.reason            # held until its partner arrives
    assert node.session.held_curve_lists == {name_t: [0.0, 2.0, 5.0]}
    level, message, _ = node.session.diagnostics()
    assert level >= 1 and 'steering.boost_torque has 3 values' in message
    assert node.session.params.steering.boost_torque == ()
    # the partner with the right length but a decreasing assist: the pair is checked as a whole
    res = _call(client.set_parameters([Parameter(name_a, value=[0.0, 3.0, 1.0])])).results[0]
    assert not res.successful and 'boost_assist' in res.reason
    res = _call(client.set_parameters([Parameter(name_a, value=[0.0, 1.0, 6.0])])).results[0]
    assert res.successful, res.reason
    wait_for(lambda: node.session.params.steering.boost_torque == (0.0, 2.0, 5.0), 10)
    assert node.session.params.steering.boost_assist == (0.0, 1.0, 6.0)
    assert node.session.held_curve_lists == {}


def test_descriptors_show_range_and_read_only(running):
    node, client = running
    d = {x.name: x for x in _call(client.describe_parameters(
        ['vehicle.mass', 'record', 'simulation.physics_rate_hz', 'steering.model'])).descriptors}
    r = d['vehicle.mass'].floating_point_range[0]
    assert (r.from_value, r.to_value) == (0.0, 1e5) and not d['vehicle.mass'].read_only
    assert d['record'].read_only and d['simulation.physics_rate_hz'].read_only
    assert 'complex' in d['steering.model'].description
    res = node.set_parameters([Parameter('vehicle.mass', value=1e30)])[0]
    assert not res.successful and 'vehicle.mass' in res.reason
