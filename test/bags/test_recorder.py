"""Recorder: rosbag2/MCAP compatibility (mcap-ros2-support, rosbags), indexes, statistics,
splitting, bounded memory, failures, SIGKILL + recover."""
from __future__ import annotations

import os
import pathlib
import signal
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import yaml

from helpers_bag import (F64, F64MA, cdr_float64, cdr_float64_array, default_params,
                         simulated_bag)
from vehicle_sim import msg_definitions
from vehicle_sim.bags.reader import BagError, BagReader
from vehicle_sim.bags import file_writer as FW, mcap as M
from vehicle_sim.bags.writer import DEFAULT_QOS, Recorder

ROOT = pathlib.Path(__file__).resolve().parents[2]
PY = sys.executable


def _rosbags():
    pytest.importorskip('rosbags')
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def _read_rosbags(path):
    """rosbags' rosbag2 Reader (a bag directory or a single .mcap), Jazzy typestore."""
    store = _rosbags()
    from rosbags.rosbag2 import Reader
    out = []
    with Reader(pathlib.Path(path)) as reader:
        for conn, t, raw in reader.messages():
            out.append((conn.topic, t, store.deserialize_cdr(raw, conn.msgtype)))
    return out


def _read_mcap_ros2(path):
    pytest.importorskip('mcap_ros2')
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    out = []
    with open(path, 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()], validate_crcs=True)
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            out.append((channel.topic, message.log_time, decoded, schema, channel))
    return out


def _write_float_bag(path, n=3000, **kw):
    rec = Recorder(str(path), **kw)
    for i in range(n):
        rec.write('/a', F64, cdr_float64(i * 0.25), i * 1_000_000)
        if i % 4 == 0:
            rec.write('/b', F64MA, cdr_float64_array([i, -i, 0.5]), i * 1_000_000)
    rec.close()
    assert rec.error is None
    return rec


# ----------------------------------------------------------------- definitions and hashes

def test_shipped_definitions_match_rosbags_jazzy():
    store = _rosbags()
    types = msg_definitions.known_types()
    assert 'std_msgs/msg/Float64' in types and 'nav_msgs/msg/Odometry' in types
    for name in types:
        enc, text = msg_definitions.definition(name)
        assert enc == 'ros2msg'
        assert text == store.generate_msgdef(name, ros_version=2)[0], name
        assert msg_definitions.type_hash(name) == store.hash_rihs01(name), name
    # dependencies are included (rosbag2's concatenated form)
    text = msg_definitions.definition('nav_msgs/msg/Odometry')[1]
    for dep in ('std_msgs/Header', 'builtin_interfaces/Time', 'geometry_msgs/PoseWithCovariance',
                'geometry_msgs/Vector3'):
        assert f'MSG: {dep}\n' in text


def test_shipped_hashes_match_what_rclpy_reports():
    pytest.importorskip('rclpy')
    import importlib

    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    types = ['std_msgs/msg/Float64', 'std_msgs/msg/Float64MultiArray', 'nav_msgs/msg/Odometry',
             'sensor_msgs/msg/Imu', 'sensor_msgs/msg/JointState', 'geometry_msgs/msg/Wrench',
             'rosgraph_msgs/msg/Clock', 'diagnostic_msgs/msg/DiagnosticArray']
    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node('hash_probe', context=ctx)
        for i, t in enumerate(types):
            pkg, _, name = t.split('/')
            cls = getattr(importlib.import_module(f'{pkg}.msg'), name)
            node.create_publisher(cls, f'hash_probe_{i}', 1)
        for i, t in enumerate(types):
            end = time.monotonic() + 5
            infos = []
            while not infos and time.monotonic() < end:
                infos = node.get_publishers_info_by_topic(f'hash_probe_{i}')
                time.sleep(0.01)
            assert infos, t
            assert str(infos[0].topic_type_hash) == msg_definitions.type_hash(t), t
        node.destroy_node()
    finally:
        ctx.try_shutdown()


def test_cdr_helpers_match_rclpy_serialisation():
    pytest.importorskip('rclpy')
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import Float64, Float64MultiArray
    assert cdr_float64(1.25) == serialize_message(Float64(data=1.25))
    ref = serialize_message(Float64MultiArray(data=[1.0, 2.0]))
    mine = cdr_float64_array([1.0, 2.0])
    assert len(mine) == len(ref) and mine[:16] == ref[:16] and mine[20:] == ref[20:]  # 16..20: pad
    assert list(deserialize_message(mine, Float64MultiArray).data) == [1.0, 2.0]


# ----------------------------------------------------------------- round trip

def _all_kinds_messages():
    """(topic, type, cdr, expected dict) for several message types, serialised by rclpy."""
    pytest.importorskip('rclpy')
    from rclpy.serialization import serialize_message

    from vehicle_sim import model
    from vehicle_sim.ros import messages
    y = np.arange(model.NY, dtype=float) * 0.1 + 0.05
    out = []
    for k in range(50):
        t = k * 10_000_000
        y = y + 0.01
        out.append(('/yaw_rate', F64, serialize_message(messages.float64(y[0])), t,
                    {'data': y[0]}))
        o = messages.odometry(t, y)
        out.append(('/odom', 'nav_msgs/msg/Odometry', serialize_message(o), t,
                    {'x': o.pose.pose.position.x, 'wz': o.twist.twist.angular.z}))
        j = messages.joint_states(t, y)
        out.append(('/steering/joint_states', 'sensor_msgs/msg/JointState', serialize_message(j),
                    t, {'pos': list(j.position), 'names': list(j.name)}))
        a = messages.applied_inputs(k, y[:model.NU])
        out.append(('/applied_inputs', F64MA, serialize_message(a), t, {'data': list(a.data)}))
        if k % 10 == 0:
            d = messages.diagnostics(t, 'vehicle_sim', 1, 'warn', [('a', '1'), ('b', 'x y')])
            out.append(('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray',
                        serialize_message(d), t, {'msg': 'warn'}))
    return out


def _check_value(topic, decoded, expect, get):
    if topic == '/yaw_rate':
        assert get(decoded, 'data') == expect['data']
    elif topic == '/odom':
        assert decoded.pose.pose.position.x == expect['x']
        assert decoded.twist.twist.angular.z == expect['wz']
    elif topic == '/steering/joint_states':
        assert list(decoded.position) == expect['pos']
        assert list(decoded.name) == expect['names']
    elif topic == '/applied_inputs':
        assert list(decoded.data) == expect['data']
    elif topic == '/diagnostics':
        assert decoded.status[0].message == expect['msg']


@pytest.mark.parametrize('compression,level', [('zstd', 1), ('zstd', 3), ('lz4', 1), ('', 1)])
def test_round_trip_with_mcap_ros2_and_rosbags(tmp_path, compression, level):
    """Every chunk compression the node offers (bag_compression) reads back in every reader."""
    msgs = _all_kinds_messages()
    bag = tmp_path / 'rt'
    rec = Recorder(str(bag), chunk_size=8192,          # several chunks
                   compression=compression, compression_level=level)
    rec.write_metadata('vehicle_sim', {'x': '1'})
    for topic, typ, cdr, t, _ in msgs:
        rec.write(topic, typ, cdr, t)
    rec.close()
    assert rec.error is None and rec.messages_written == len(msgs)
    assert sorted(os.listdir(bag)) == ['metadata.yaml', 'rt_0.mcap']
    by_key = {}
    for topic, typ, cdr, t, expect in msgs:
        by_key.setdefault((topic, t), expect)

    # mcap-ros2-support: decodes from the schemas in the file, validates chunk CRCs
    got = _read_mcap_ros2(bag / 'rt_0.mcap')
    assert len(got) == len(msgs)
    for topic, t, decoded, schema, channel in got:
        assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
        _check_value(topic, decoded, by_key[(topic, t)], getattr)

    # rosbags: Reader on the directory (metadata.yaml) and on the single .mcap
    for path in (bag, bag / 'rt_0.mcap'):
        got = _read_rosbags(path)
        assert len(got) == len(msgs)
        assert [t for _, t, _ in got] == sorted(t for _, t, _ in got)
        for topic, t, decoded in got:
            _check_value(topic, decoded, by_key[(topic, t)], getattr)

    # and our own reader
    with BagReader(str(bag)) as reader:
        assert reader.message_count == len(msgs)
        seen = [(m.topic, m.log_time, m.data) for m in reader.messages()]
        assert sorted(seen) == sorted((tp, t, cdr) for tp, _, cdr, t, _ in msgs)
        tab = reader.tables(['/odom'])['/odom']
        assert list(tab.columns['pose.pose.position.x']) == [
            e['x'] for tp, _, _, _, e in msgs if tp == '/odom']


def test_hand_packed_hot_path_records_are_the_mcap_librarys_bytes(tmp_path):
    """The two records Recorder packs by hand (for speed) against mcap.records serialising the
    same values: a Message in the chunk, and a MessageIndex of two channels' entries."""
    from mcap.data_stream import RecordBuilder
    from mcap.records import Message, MessageIndex
    payload = cdr_float64(0.25)
    rec = Recorder(str(tmp_path / 'hp'), chunk_duration=1e9)
    rec.write('/a', F64, payload, 1_000, 2_000)
    rec.write('/b', F64, payload, 3_000)
    rec.write('/a', F64, payload, 5_000)
    w = rec._writer
    lib = RecordBuilder()
    offsets = {}
    for cid, log, pub in ((1, 1_000, 2_000), (2, 3_000, 3_000), (1, 5_000, 5_000)):
        # a chunk opens with the schema and the channel records of each new topic
        if cid not in offsets:
            lib.write(w.schemas[1] if cid == 1 else b'')
            lib.write(w.channels[cid])
        offsets.setdefault(cid, []).append((log, lib.count))
        Message(channel_id=cid, sequence=0, log_time=log, publish_time=pub,
                data=payload).write(lib)
    assert bytes(w.buf) == lib.end()
    for cid, entries in offsets.items():
        packed = M.message_index_record(cid, bytes(w.chunk_index[cid]))
        assert packed == M.encode(MessageIndex(channel_id=cid, records=entries))
    rec.close()
    assert rec.error is None


def test_recorder_options_from_the_node_parameters():
    from vehicle_sim import params as prm
    from vehicle_sim.bags.writer import recorder_options
    p = prm.load(str(ROOT / 'config' / 'default.yaml'))
    assert recorder_options(p.node) == {
        'chunk_duration': 1.0, 'split_size': 0, 'split_duration': 0.0, 'chunk_size': 1 << 20,
        'compression': 'zstd', 'compression_level': 1}
    q = p.replace(bag_compression='none', bag_compression_level=7.0, bag_chunk_size=4096.0,
                  bag_split_size=1e6)
    assert recorder_options(q.node) == {
        'chunk_duration': 1.0, 'split_size': 1_000_000, 'split_duration': 0.0,
        'chunk_size': 4096, 'compression': '', 'compression_level': 7}
    with pytest.raises(prm.ParameterError, match="'bag_compression_level' = 2.5 must be a whole"):
        p.replace(bag_compression_level=2.5)
    with pytest.raises(prm.ParameterError, match="'bag_compression' = 'gzip' is not one of"):
        p.replace(bag_compression='gzip')


def test_metadata_yaml_parses_with_rosbags_and_matches_mcap_statistics(tmp_path):
    _rosbags()
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader
    _write_float_bag(tmp_path / 'm', chunk_size=4096)
    meta = yaml.safe_load((tmp_path / 'm' / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['ros_distro'] and info['compression_format'] == '' and info['custom_data'] is None
    with open(tmp_path / 'm' / 'm_0.mcap', 'rb') as fh:
        summary = make_reader(fh).get_summary()
    stats = summary.statistics
    with Reader(tmp_path / 'm') as r:        # parses metadata.yaml (v9)
        assert r.message_count == stats.message_count == info['message_count'] == 3750
        assert r.start_time == stats.message_start_time
        assert r.duration == stats.message_end_time - stats.message_start_time + 1
        assert info['duration']['nanoseconds'] == stats.message_end_time - stats.message_start_time
        counts = {c.topic: c.msgcount for c in r.connections}
        assert counts == {'/a': 3000, '/b': 750}
        for c in r.connections:
            q = c.ext.offered_qos_profiles
            assert len(q) == 1 and q[0].reliability.name == 'RELIABLE'
            assert c.digest == msg_definitions.type_hash(c.msgtype)
    by_channel = {summary.channels[cid].topic: n for cid, n in stats.channel_message_counts.items()}
    topics = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert by_channel == topics
    assert info['files'] == [{'path': 'm_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': 0},
                              'duration': {'nanoseconds': 2_999_000_000},
                              'message_count': 3750}]
    assert stats.chunk_count == len(summary.chunk_indexes) > 1


def test_mcap_records_as_rosbag2_writes_them(tmp_path):
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader
    _write_float_bag(tmp_path / 'r', n=500)
    path = tmp_path / 'r' / 'r_0.mcap'
    with open(path, 'rb') as fh:
        records = list(StreamReader(fh, validate_crcs=True).records)   # chunk/data/summary CRCs
    with open(path, 'rb') as fh:
        records += list(StreamReader(fh, emit_chunks=True).records)
    kinds = {type(r).__name__ for r in records}
    for kind in ('Header', 'Schema', 'Channel', 'Chunk', 'MessageIndex', 'ChunkIndex',
                 'Statistics', 'Metadata', 'MetadataIndex', 'SummaryOffset', 'DataEnd', 'Footer'):
        assert kind in kinds
    header = records[0]
    assert header.profile == 'ros2'
    assert all(r.compression == 'zstd' for r in records if type(r).__name__ == 'Chunk')
    with open(path, 'rb') as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        for ch in summary.channels.values():
            assert ch.message_encoding == 'cdr'
            assert yaml.safe_load(ch.metadata['offered_qos_profiles']) == [DEFAULT_QOS]
            assert ch.metadata['topic_type_hash'].startswith('RIHS01_')
        for s in summary.schemas.values():
            assert s.encoding == 'ros2msg' and s.data.decode() == \
                msg_definitions.definition(s.name)[1]
        metas = {m.name: m.metadata for m in reader.iter_metadata()}
    serialized = yaml.safe_load(metas['rosbag2']['serialized_metadata'])
    on_disk = yaml.safe_load((tmp_path / 'r' / 'metadata.yaml').read_text())
    assert serialized == on_disk['rosbag2_bagfile_information']


def test_split_by_size_and_duration(tmp_path):
    _rosbags()
    for name, kw in (('size', {'split_size': 20_000, 'chunk_size': 4096}),
                     ('dur', {'split_duration': 0.5})):
        bag = tmp_path / name
        rec = Recorder(str(bag), **kw)
        rec.write_metadata('vehicle_sim', {'k': 'v'})
        for i in range(4000):
            rec.write('/a', F64, cdr_float64(float(i)), i * 1_000_000)
        rec.close()
        assert rec.error is None
        files = sorted(p.name for p in bag.glob('*.mcap'))
        assert len(files) >= 4, files
        info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
        assert info['relative_file_paths'] == [f'{name}_{i}.mcap' for i in range(len(files))]
        assert sum(f['message_count'] for f in info['files']) == 4000
        got = _read_rosbags(bag)
        assert [m.data for _, _, m in got] == [float(i) for i in range(4000)]
        if name == 'dur':
            for f in info['files'][:-1]:
                assert f['duration']['nanoseconds'] <= 500_000_000
        with BagReader(str(bag)) as r:
            # every file carries the header metadata; duplicates are merged
            assert r.metadata_named('vehicle_sim') == [{'k': 'v'}]
            for f in r.files:
                assert any(n == 'vehicle_sim' for n, _ in f.metadata())


def test_memory_bounded_and_chunks_flushed_by_wall_clock(tmp_path):
    rec = Recorder(str(tmp_path / 'mem'), chunk_size=64 * 1024, chunk_duration=0.2)
    data = cdr_float64_array(range(100))           # ~800 B
    peak = 0
    for i in range(5000):
        rec.write('/big', F64MA, data, i * 1_000_000)
        peak = max(peak, len(rec._writer.buf))
    assert peak < 64 * 1024 + 1000
    # time-based: a slow trickle still reaches the disk within chunk_duration
    path = rec.files[-1]
    size0 = os.path.getsize(path)
    for i in range(5000, 5005):
        rec.write('/big', F64MA, data, i * 1_000_000)
        time.sleep(0.06)
    assert os.path.getsize(path) > size0
    rec.close()


def test_unwritable_directory_gives_an_error_not_an_exception(tmp_path):
    rec = Recorder('/dev/null/cannot/be/here')
    assert rec.error and rec.error.startswith('recording stopped:') and '\n' not in rec.error
    rec.write('/a', F64, cdr_float64(1.0), 0)
    rec.write_metadata('x', {'a': 'b'})
    rec.close()
    assert rec.messages_written == 0
    # an existing bag is never overwritten
    _write_float_bag(tmp_path / 'exists', n=10)
    again = Recorder(str(tmp_path / 'exists'))
    assert again.error and 'already holds a bag' in again.error


def test_full_disk_stops_recording_quietly(tmp_path, monkeypatch):
    monkeypatch.setattr(Recorder, '_open', staticmethod(
        lambda path: open('/dev/full', 'wb', buffering=0)))
    rec = Recorder(str(tmp_path / 'full'), chunk_size=4096)
    for i in range(2000):
        rec.write('/a', F64, cdr_float64(float(i)), i * 1_000_000)
    assert rec.error is not None and 'No space left on device' in rec.error
    n = rec.messages_written
    rec.write('/a', F64, cdr_float64(0.0), 10**10)
    assert rec.messages_written == n < 2000
    rec.close()      # no exception


# ----------------------------------------------------------------- the same bytes as ever

def _fixed_stream(rec):
    """Two topics, metadata before and between the messages; the same every time."""
    rec.write_metadata('vehicle_sim', {'a': '1'})
    for i in range(6000):
        rec.write('/a', F64, cdr_float64(i * 0.25), i * 1_000_000)
        if i % 3 == 0:
            rec.write('/b', F64MA, cdr_float64_array([i, -i, 0.5]), i * 1_000_000)
        if i % 2500 == 0:
            rec.write_metadata('vehicle_sim.reset', {'step': str(i)})


def _bag_bytes(bag) -> dict:
    return {p.name: p.read_bytes() for p in sorted(bag.iterdir())}


def test_same_bytes_as_the_synchronous_writer(tmp_path, monkeypatch):
    """The files the synchronous writer of commit c71310f (compression and file writes on the
    caller's thread) wrote for this stream, split by size: sha256 of all of them (name and
    bytes, in name order) and of metadata.yaml. Uncompressed chunks, so the figure does not
    depend on the zstd version; the library string is fixed so it does not depend on ours."""
    import hashlib
    header = M.header_record
    monkeypatch.setattr(FW, 'header_record', lambda: header(library='vehicle_sim test'))
    rec = Recorder(str(tmp_path / 'bag'), chunk_duration=1e9, chunk_size=4096,
                   split_size=40_000, compression='', ros_distro='jazzy')
    _fixed_stream(rec)
    rec.close()
    assert rec.error is None
    files = _bag_bytes(tmp_path / 'bag')
    assert len(files) == 13 + 1          # 13 .mcap files and metadata.yaml
    digest = hashlib.sha256(b''.join(n.encode() + b for n, b in files.items())).hexdigest()
    assert digest == GOLDEN_SHA256


GOLDEN_SHA256 = 'f6dfab31e9888e46f38da6bed7e70a10acc77dee6da978db853df0b903d350db'


# ----------------------------------------------------------------- the writer thread

def _check_offsets(path):
    """Every chunk and metadata index points at the record it names, in file order; each chunk
    is followed by exactly its message indexes."""
    from mcap.reader import make_reader
    data = path.read_bytes()

    def rec_at(offset):
        op, length = struct.unpack_from('<BQ', data, offset)
        return op, 9 + length

    with open(path, 'rb') as fh:
        summary = make_reader(fh).get_summary()
    assert summary.statistics.chunk_count == len(summary.chunk_indexes) > 1
    end = 8 + rec_at(8)[1]                       # magic, header
    for ci in summary.chunk_indexes:
        assert rec_at(ci.chunk_start_offset) == (0x06, ci.chunk_length)
        at = ci.chunk_start_offset + ci.chunk_length
        assert list(ci.message_index_offsets.values()) == sorted(ci.message_index_offsets.values())
        for cid, offset in sorted(ci.message_index_offsets.items()):
            op, length = rec_at(offset)
            assert offset == at and op == 0x07 and struct.unpack_from('<H', data, at + 9)[0] == cid
            at += length
        assert at - ci.chunk_start_offset - ci.chunk_length == ci.message_index_length
        assert ci.chunk_start_offset >= end
        end = at
    for mi in summary.metadata_indexes:
        assert rec_at(mi.offset) == (0x0C, mi.length)
        assert data[mi.offset + 13:mi.offset + 13 + len(mi.name)] == mi.name.encode()


def test_a_disk_slower_than_the_producer_blocks_it_and_changes_no_byte(tmp_path, monkeypatch):
    """The writer thread is held before its first chunk: the producer fills the queue, blocks on
    the next chunk (never drops or buffers more), and goes on when the disk does; the file is
    the same as with a disk that never waits."""
    from mcap.stream_reader import StreamReader
    kw = dict(chunk_duration=1e9, chunk_size=4096, ros_distro='jazzy')
    rec = Recorder(str(tmp_path / 'fast' / 'bag'), **kw)
    _fixed_stream(rec)
    rec.close()
    reference = _bag_bytes(tmp_path / 'fast' / 'bag')
    _check_offsets(tmp_path / 'fast' / 'bag' / 'bag_0.mcap')
    per_chunk = []
    for r in StreamReader(open(tmp_path / 'fast' / 'bag' / 'bag_0.mcap', 'rb'),
                          emit_chunks=True).records:
        if type(r).__name__ == 'Chunk':
            per_chunk.append(0)
        elif type(r).__name__ == 'MessageIndex':
            per_chunk[-1] += len(r.records)
    # held: one chunk taken by the thread, QUEUE_DEPTH queued, the producer blocked on the next
    held = sum(per_chunk[:FW.QUEUE_DEPTH + 2])
    assert held < 8000

    gate = threading.Event()
    write_chunk = FW.McapFileWriter._write_chunk

    def slow_disk(self, *args):
        gate.wait()
        write_chunk(self, *args)

    monkeypatch.setattr(FW.McapFileWriter, '_write_chunk', slow_disk)
    rec = Recorder(str(tmp_path / 'slow' / 'bag'), **kw)
    producer = threading.Thread(target=_fixed_stream, args=(rec,))
    producer.start()
    try:
        end = time.monotonic() + 30
        while rec.messages_written < held and time.monotonic() < end:
            time.sleep(0.01)
        time.sleep(0.2)                  # it stays there: blocked, not merely slow
        assert rec.messages_written == held and producer.is_alive()
    finally:
        gate.set()
        producer.join()
    rec.close()
    assert rec.error is None and rec.messages_written == 8000
    assert _bag_bytes(tmp_path / 'slow' / 'bag') == reference


class _FillingDisk:
    """A file that takes the header, then (once `full` is set) fails every write like a full
    disk."""

    def __init__(self, path, full):
        self._fh, self._full = open(path, 'xb', buffering=0), full

    def write(self, blob):
        if self._full.is_set():
            raise OSError(28, 'No space left on device')
        return self._fh.write(blob)

    def flush(self):
        pass

    def fileno(self):
        return self._fh.fileno()

    def close(self):
        self._fh.close()


@pytest.mark.parametrize('call', ['write', 'poll', 'flush', 'write_metadata', 'close'])
def test_a_failure_on_the_writer_thread_is_one_line_on_the_next_call(tmp_path, monkeypatch,
                                                                     call):
    hooked = []
    monkeypatch.setattr(threading, 'excepthook', hooked.append)
    full = threading.Event()
    monkeypatch.setattr(Recorder, '_open', staticmethod(lambda path: _FillingDisk(path, full)))
    rec = Recorder(str(tmp_path / 'full'), chunk_duration=1e9, fsync=False)
    rec.write_metadata('vehicle_sim', {'a': '1'})
    for i in range(100):
        rec.write('/a', F64, cdr_float64(float(i)), i * 1_000_000)
    full.set()
    rec.flush()                          # the chunk goes to the writer thread, which fails
    thread = rec._writer._thread
    rec._writer._queue.join()
    assert rec.error is None             # nothing is raised or printed on the thread
    if call == 'write':
        rec.write('/a', F64, cdr_float64(0.0), 10**9)
    elif call == 'write_metadata':
        rec.write_metadata('x', {'b': 'c'})
    else:
        getattr(rec, call)()
    what = {'write_metadata': 'cannot write metadata',
            'close': 'cannot finalise bag'}.get(call, 'cannot write')
    assert rec.error == f'recording stopped: {what} {rec.path}: No space left on device'
    n = rec.messages_written
    assert n == (101 if call == 'write' else 100)
    rec.write('/a', F64, cdr_float64(0.0), 2 * 10**9)
    rec.poll()
    rec.close()                          # no exception
    assert rec.messages_written == n and hooked == [] and not thread.is_alive()


# ----------------------------------------------------------------- SIGKILL and recover

WRITER = r'''
import sys, time, struct
sys.path.insert(0, {test_dir!r})
from helpers_bag import cdr_float64
from vehicle_sim.bags import file_writer as FW, mcap as M, writer as R
flushed = open(sys.argv[2], 'w', buffering=1)
orig = FW.McapFileWriter._write_chunk
written = [0]
def write_chunk(self, data, chunk_index, start, end):   # on the writer thread, once on disk
    orig(self, data, chunk_index, start, end)
    written[0] += sum(len(e) // 16 for e in chunk_index.values())
    flushed.write(f'{{written[0]}}\n')
FW.McapFileWriter._write_chunk = write_chunk
rec = R.Recorder(sys.argv[1], chunk_duration=0.05)
rec.write_metadata('vehicle_sim', {{'a': '1'}})
i = 0
while True:
    rec.write('/a', 'std_msgs/msg/Float64', cdr_float64(float(i)), i * 1000000)
    i += 1
    if i % 200 == 0:
        time.sleep(0.005)
'''


@pytest.mark.slow
def test_sigkill_mid_run_then_recover_loses_at_most_the_last_chunk(tmp_path):
    script = tmp_path / 'writer.py'
    script.write_text(WRITER.format(test_dir=str(ROOT / 'test' / 'bags')))
    bag = tmp_path / 'killed'
    log = tmp_path / 'flushed.txt'
    proc = subprocess.Popen([PY, str(script), str(bag), str(log)], cwd=ROOT)
    try:
        end = time.monotonic() + 30
        while time.monotonic() < end:
            if log.exists() and len(log.read_text().split()) >= 8:
                break
            time.sleep(0.05)
        time.sleep(0.13)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    flushed = [int(x) for x in log.read_text().split()]
    assert len(flushed) >= 8
    # before recovery: a clean error that points at recover
    with pytest.raises(BagError, match='recover'):
        BagReader(str(bag))
    from vehicle_sim.bags.cli import main
    assert main(['recover', str(bag)]) == 0
    got = _read_rosbags(bag)
    values = [m.data for _, _, m in got]
    n = len(values)
    assert values == [float(i) for i in range(n)]         # an intact prefix
    assert n >= flushed[-1]                                # every flushed chunk is back
    assert n <= flushed[-1] + (flushed[-1] - flushed[-2]) * 3 + 1000
    with BagReader(str(bag)) as r:
        assert r.metadata_named('vehicle_sim') == [{'a': '1'}]
        assert r.message_count == n
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == n


def test_recover_keeps_finalised_files_and_is_idempotent(tmp_path):
    _write_float_bag(tmp_path / 'ok', n=100)
    (tmp_path / 'ok' / 'metadata.yaml').unlink()
    from vehicle_sim.bags.recover import recover
    rep = recover(str(tmp_path / 'ok'))
    assert [f.rewritten for f in rep.files] == [False]
    with BagReader(str(tmp_path / 'ok')) as r:
        assert r.message_count == 125
    rep = recover(str(tmp_path / 'ok'))
    assert rep.metadata_written


# ----------------------------------------------------------------- with the real Session

def test_session_run_round_trips_through_both_readers(tmp_path):
    pytest.importorskip('rclpy')
    from vehicle_sim.ros.messages import Codec
    from vehicle_sim.session import Session
    frames = []
    rec = Recorder(str(tmp_path / 's'))
    s = Session(default_params(), codec=Codec(), recorder=rec,
                on_frame=lambda k, t, y, u: frames.append((t, y[0])))
    s.submit('speed_cmd', 20.0, at_step=0)
    s.submit('steering_wheel_angle_cmd', 0.4, at_step=300)
    s.run_to(1500)
    rec.close()
    assert rec.error is None and not s.recorder_error
    got = [(t, m.data) for topic, t, m in _read_rosbags(tmp_path / 's') if topic == '/yaw_rate']
    assert got == frames
    dec = [(t, d.data) for topic, t, d, _, _ in _read_mcap_ros2(tmp_path / 's' / 's_0.mcap')
           if topic == '/yaw_rate']
    assert sorted(dec) == frames


def test_recover_skips_a_damaged_chunk_and_keeps_the_rest(tmp_path):
    from vehicle_sim.bags.reader import McapFile
    from vehicle_sim.bags.recover import recover
    _write_float_bag(tmp_path / 'd', n=3000, chunk_size=4096)
    path = tmp_path / 'd' / 'd_0.mcap'
    f = McapFile(str(path))
    chunks = f.chunks
    f.close()
    victim = chunks[len(chunks) // 2]
    data = bytearray(path.read_bytes())
    mid = victim.offset + victim.length // 2
    data[mid:mid + 8] = b'\xff' * 8                 # payload damaged, framing intact
    path.write_bytes(bytes(data))
    with pytest.raises(BagError, match='corrupt chunk'):
        with BagReader(str(tmp_path / 'd')) as r:
            r.verify()
    rep = recover(str(tmp_path / 'd'))
    assert rep.files[0].rewritten and 'skipped 1 damaged chunk' in rep.files[0].reason
    with BagReader(str(tmp_path / 'd')) as r:
        r.verify()
        vals = r.tables(['/a'])['/a'].columns['data']
    lost = 3000 - len(vals)
    assert 0 < lost < 400                          # one chunk's worth, the rest kept
    assert vals[-1] == 2999 * 0.25
