"""Outputs go out over DDS only while subscribed (vehicle_sim.ros.publishers); the bag records every
output at every publish period regardless, and a subscriber that appears mid-run receives.

Expected values come from a second source, not from the publishing code: the bag's own
re-simulation (`vehicle_sim_bag check`, bit for bit) for completeness, and the recorded CDR bytes
for what a late subscriber receives (the message recorded at the same stamp, field by field).
"""
from __future__ import annotations

import pytest

from conftest import CONFIG, wait_for
from vehicle_sim import params

rclpy = pytest.importorskip('rclpy')
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from vehicle_sim.ros import publishers  # noqa: E402
from vehicle_sim.bags.check import check  # noqa: E402
from vehicle_sim.bags.reader import BagReader  # noqa: E402
from vehicle_sim.ros.node import VehicleSimNode  # noqa: E402
from vehicle_sim.topics import OUTPUT_TOPICS  # noqa: E402


def overrides(**extra):
    flat = params.flat_from_yaml_text((CONFIG / 'default.yaml').read_text())
    flat.update({'real_time_factor': 5.0, 'command_timeout': 0.0, 'publish_clock': True})
    flat.update(extra)
    return [Parameter(k, value=float(v) if isinstance(v, int) and not isinstance(v, bool) else v)
            for k, v in flat.items()]


def test_cache_follows_the_subscription_count(ros):
    """refresh() reads the counts again only after REFRESH_S (or when forced); publish() sends
    only while the cached count says someone subscribes."""
    node = ros.node('pub_cache')
    outs = publishers.OutputPublishers(node, QoSProfile(depth=10))
    outs.add('signal', Float64, 'pub_cache_signal')
    assert outs.subscribed == {'signal': False}
    outs.refresh(now=100.0)
    got = []
    sub_node = ros.node('pub_cache_listener')
    sub_node.create_subscription(Float64, 'pub_cache_signal', got.append, QoSProfile(depth=100))
    wait_for(lambda: outs.pubs['signal'].get_subscription_count() > 0, 30)
    outs.refresh(now=100.0 + 0.5 * publishers.REFRESH_S)    # too early: still the cached False
    assert outs.subscribed['signal'] is False
    assert outs.publish('signal', Float64(data=1.0))        # known name, not sent
    outs.refresh(now=100.0 + 2 * publishers.REFRESH_S)   # (2x: no rounding at the edge)
    assert outs.subscribed['signal'] is True
    assert outs.any_subscribed() and not outs.any_subscribed(exclude=('signal',))
    outs.publish('signal', Float64(data=2.0))
    wait_for(lambda: got, 10)
    assert [m.data for m in got] == [2.0]
    assert not outs.publish('unknown', Float64(data=3.0))
    ros.remove(sub_node)
    wait_for(lambda: outs.pubs['signal'].get_subscription_count() == 0, 30)
    outs.refresh(force=True)
    assert outs.subscribed['signal'] is False
    ros.remove(node)


def test_unsubscribed_outputs_still_recorded_every_period_and_late_subscriber(ros, tmp_path):
    """No subscriber to anything at first: nothing published over DDS (the cache says so), yet
    the bag holds every output at every 10 ms period and checks bit for bit. A subscriber to odom
    that appears mid-run receives, from then on, exactly the messages recorded at those stamps."""
    node = VehicleSimNode(context=ros.context, parameter_overrides=overrides(
        record=True, record_dir=str(tmp_path), bag_name='quiet'))
    ros.add(node)
    node.start()
    late_node = None
    try:
        wait_for(lambda: node.session.k >= 1000, 60)           # 1 s of simulation
        # (nothing in this test subscribes yet; another DDS participant on this domain would)
        assert not node._outputs.any_subscribed()
        assert node.live._drawn_stamp is None                  # live view built nothing
        late_node = ros.node('late_subscriber')
        odoms, joints = [], []
        late_node.create_subscription(Odometry, 'odom', odoms.append, QoSProfile(depth=1000))
        late_node.create_subscription(JointState, 'joint_states', joints.append,
                                      QoSProfile(depth=100))
        wait_for(lambda: len(odoms) >= 20 and joints, 60)
        assert node._outputs.subscribed['odom'] and not node._outputs.subscribed['yaw_rate']
    finally:
        node.stop()
        ros.remove(node)
        if late_node is not None:
            ros.remove(late_node)
    assert node.session.recorder_error == ''
    # the live view's joint_states carry the simulation time of a publish boundary
    assert (joints[0].header.stamp.nanosec % 10_000_000) == 0
    with BagReader(str(tmp_path / 'quiet')) as bag:
        result = check(bag)
        recorded_odom = {}
        for topic, log_time, data in _messages(bag, '/odom'):
            recorded_odom[log_time] = data
        topics = dict(bag.topics)
        counts = {t: bag.topics[t].count for t in bag.topics}
    assert result.ok and result.signals
    assert all(s.max_error == 0.0 for s in result.signals), [
        (s.name, s.max_error) for s in result.signals if s.max_error]        # bit for bit
    # every output (but /clock, /diagnostics and the reference-path outputs: no path here) at
    # every publish period from t = 0 to the end
    periodic = [('/' + t if not t.startswith('/') else t) for n, (t, _) in OUTPUT_TOPICS.items()
                if n not in ('clock', 'diagnostics', 'applied_inputs', 'lateral_offset',
                             'heading_error', 'path_curvature', 'path_curvature_preview')]
    n_periods = node.session.publishes
    for topic in periodic:
        assert topic in topics, topic
        assert counts[topic] == n_periods, (topic, counts[topic], n_periods)
    assert sorted(recorded_odom) == [k * 10_000_000 for k in range(n_periods)]
    # what the late subscriber received is what was recorded, period after period
    stamps = []
    for msg in odoms:
        t = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        stamps.append(t)
        assert deserialize_message(recorded_odom[t], Odometry) == msg     # every field
    assert stamps == sorted(stamps) and stamps[0] > 0


def _messages(bag, topic):
    """(topic, log_time_ns, cdr bytes) of one topic, straight from the MCAP files."""
    from mcap.reader import make_reader
    import pathlib
    for path in sorted(pathlib.Path(bag.path).glob('*.mcap')):
        with open(path, 'rb') as fh:
            for _, channel, message in make_reader(fh).iter_messages(topics=[topic]):
                yield channel.topic, message.log_time, message.data
