"""rosbag2-compatible MCAP bag writer (no rclpy, no rosbag2).

A bag is a directory ``<dir>/`` holding ``metadata.yaml`` (rosbag2 format version 9, as ROS 2
Jazzy writes it) and one or more MCAP files ``<name>_<i>.mcap`` (``<name>`` = the directory's
name), each with:

* profile ``ros2``; one schema per message type, encoding ``ros2msg``, holding the full message
  definition with its dependencies (rosbag2's ``====...\\nMSG: pkg/Name`` concatenation);
* one channel per topic, message encoding ``cdr``, channel metadata ``offered_qos_profiles``
  (YAML, as rosbag2 writes it) and ``topic_type_hash`` (RIHS01);
* messages in zstd-compressed chunks, each followed by its message indexes; a chunk is closed
  when it reaches ``chunk_size`` bytes or is ``chunk_duration`` wall-clock seconds old, so memory
  stays bounded and a SIGKILL loses at most the open chunk and the closed ones the writer thread
  has not written yet (normally none, see :class:`McapFileWriter`);
* Metadata records written with :meth:`Recorder.write_metadata` (outside chunks, in order with
  the chunks), plus rosbag2's own ``rosbag2`` record (key ``serialized_metadata``) at file close;
* a summary section: schemas, channels, statistics, chunk indexes, metadata indexes, summary
  offsets; data-section, chunk and summary CRCs.

Every record is built by :mod:`vehicle_sim.bags.mcap`: by the mcap library's record classes
(``mcap.records``) serialised by its ``RecordBuilder``, except the two of the hot path, the
Message records packed into the open chunk and each chunk's MessageIndex from packed pairs (8x
and ~100x faster than the library's; BENCHMARKS.md, bench/mcap_writer.py). ``mcap.writer.Writer`` is not used: it compresses on the
caller's thread and has no zstd level or chunk age limit.

The caller's thread only appends messages to the open chunk; compression, file writes and fsync
happen on one writer thread per file (:class:`McapFileWriter`), so a real-time loop does not wait
for them. Failures (unwritable directory, full disk, ...), on either thread, never raise:
:attr:`Recorder.error` becomes a one-line message on the caller's next call and later calls do
nothing, so a simulation can keep running without its bag.
``vehicle_sim_bag recover`` turns a bag left by a killed writer back into a valid, indexed one.
While it writes, a Recorder holds an advisory lock on ``<dir>/.vehicle_sim_recording.lock``
(:mod:`vehicle_sim.bags.lock`; released on close or failure, dropped by the kernel on SIGKILL), so
the bag tools refuse a bag that is being recorded.

    rec = Recorder('bags/run1')
    rec.write('/yaw_rate', 'std_msgs/msg/Float64', cdr_bytes, log_time_ns)
    rec.write_metadata('vehicle_sim', {'physics_rate_hz': '1000', ...})
    rec.close()
"""
from __future__ import annotations

import os
import time
from time import monotonic as _monotonic
from typing import Iterable, Mapping

from .. import msg_definitions
from . import lock
from .file_writer import ChunkCosts, McapFileWriter, open_new
from .mcap import INDEX_ENTRY, MESSAGE_RECORD_HEAD, OP_MESSAGE, channel_record, schema_record
from .metadata import INT64_MAX, bag_metadata, qos_yaml, to_yaml, write_metadata_yaml

# rmw's "infinite" duration as rosbag2 stores it (RMW_DURATION_INFINITE = INT64_MAX ns)
INFINITE = {'sec': 9223372036, 'nsec': 854775807}
# What a Jazzy rosbag2 recorder sees for a publisher (endpoint info carries no history/depth).
DEFAULT_QOS = {'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
               'durability': 'volatile', 'deadline': INFINITE, 'lifespan': INFINITE,
               'liveliness': 'automatic', 'liveliness_lease_duration': INFINITE,
               'avoid_ros_namespace_conventions': False}

# The two records of the hot path are laid out by hand (bench/mcap_writer.py): a Message record
# packed straight into the open chunk, and the message index entries as packed (time, offset)
# pairs (MESSAGE_RECORD_HEAD, INDEX_ENTRY). mcap's Message.write / MessageIndex.write do the
# same in ~10 Python calls per message.


class _Topic:
    __slots__ = ('id', 'schema_id', 'name', 'type', 'qos', 'qos_yaml', 'hash', 'record', 'count')

    def __init__(self, cid, sid, name, type_name, qos, type_hash):
        self.id, self.schema_id, self.name, self.type = cid, sid, name, type_name
        self.qos = [dict(q) for q in qos]
        self.qos_yaml = qos_yaml(self.qos)
        self.hash = type_hash
        self.record = channel_record(cid, sid, name, 'cdr', {
            'offered_qos_profiles': self.qos_yaml, 'topic_type_hash': type_hash})
        self.count = 0          # messages in closed files (see Recorder.bag_metadata)


def recorder_options(node) -> dict:
    """Recorder keyword arguments from the node's recorder parameters (``Params.node``: the
    ``bag_*`` names of docs/node.md, validated by vehicle_sim.params)."""
    return {'chunk_duration': node.bag_chunk_duration, 'split_size': int(node.bag_split_size),
            'split_duration': node.bag_split_duration, 'chunk_size': int(node.bag_chunk_size),
            'compression': '' if node.bag_compression == 'none' else node.bag_compression,
            'compression_level': int(node.bag_compression_level)}


class Recorder:
    """Write a rosbag2-compatible MCAP bag directory; see the module docstring.

    path: the bag directory (created; it must not hold a bag already). The files are
    ``<basename(path)>_<i>.mcap``.
    chunk_duration: wall-clock seconds after which an open chunk is written out (bounds what a
    SIGKILL or power loss can lose); chunk_size: uncompressed bytes per chunk.
    compression: of the chunks, 'zstd', 'lz4' or '' (none); compression_level: zstd's level
    (lz4 uses lz4.frame's default). Defaults from bench/chunk_sweep.py (docs/bags.md).
    split_size: start a new file once the current one holds this many bytes (0: never).
    split_duration: start a new file when a message's log time is more than this many seconds
    after the current file's first message (0: never).
    """

    def __init__(self, path: str, *, chunk_duration: float = 1.0, split_size: int = 0,
                 split_duration: float = 0.0, chunk_size: int = 1 << 20,
                 compression: str = 'zstd', compression_level: int = 1, fsync: bool = True,
                 ros_distro: str | None = None, custom_data: Mapping[str, str] | None = None):
        self.path = os.path.abspath(path)
        self.name = os.path.basename(self.path.rstrip(os.sep)) or 'bag'
        self.chunk_duration = float(chunk_duration)
        self.split_size = int(split_size)
        self.split_duration_ns = int(round(float(split_duration) * 1e9))
        self.chunk_size = int(chunk_size) if not split_size else min(int(chunk_size),
                                                                     max(1024, int(split_size)))
        self.compression = compression
        self.compression_level = compression_level
        self.fsync = fsync
        self.ros_distro = ros_distro or os.environ.get('ROS_DISTRO') or 'jazzy'
        self.custom_data = dict(custom_data or {})
        self.error: str | None = None
        self.messages_written = 0
        self.closed = False
        self._topics: dict[str, _Topic] = {}
        self._cids: dict[str, int] = {}
        self._schemas: dict[str, tuple[int, bytes]] = {}
        self._files: list[dict] = []          # rosbag2 FileInformation, per file
        self._sticky: list[tuple[str, dict]] = []   # metadata written before any message
        self._writer: McapFileWriter | None = None
        self._file_start = INT64_MAX
        self._lock_fd: int | None = None
        self._costs = ChunkCosts()           # of closed files; see chunk_costs
        try:
            if os.path.isdir(self.path) and any(
                    f == 'metadata.yaml' or f.endswith('.mcap') for f in os.listdir(self.path)):
                raise FileExistsError(f'bag directory already holds a bag: {self.path}')
            os.makedirs(self.path, exist_ok=True)
            self._lock_fd = lock.acquire(self.path)   # readers refuse the bag until close
            self._open_file()
        except (OSError, ValueError, ImportError) as exc:
            self._fail(exc, 'cannot create bag')

    # -- public API
    @property
    def files(self) -> list[str]:
        """Paths of the MCAP files written so far."""
        return [os.path.join(self.path, f['path']) for f in self._files]

    @property
    def chunk_costs(self) -> ChunkCosts:
        """What closing chunks has cost the writer threads so far (read after close() for the
        exact figure: the current file's thread may be busy)."""
        total = ChunkCosts()
        total.merge(self._costs)
        if self._writer is not None:
            total.merge(self._writer.chunk_costs)
        return total

    def add_topic(self, topic: str, type_name: str, *, qos: Iterable[Mapping] | None = None,
                  type_hash: str | None = None, definition: tuple[str, str] | None = None) -> None:
        """Declare a topic (optional: write() declares unknown topics with defaults).

        qos: the offered QoS profiles (rosbag2 v9 dicts, see DEFAULT_QOS); type_hash: RIHS01
        hash (default: the shipped one); definition: (encoding, text) of the schema.
        """
        if self.error is not None or self.closed or topic in self._topics:
            return
        try:
            schema = self._schemas.get(type_name)
            if schema is None:
                encoding, text = definition or msg_definitions.definition(type_name)
                sid = len(self._schemas) + 1
                schema = (sid, schema_record(sid, type_name, encoding, text.encode('utf-8')))
                self._schemas[type_name] = schema
            t = _Topic(len(self._topics) + 1, schema[0], topic, type_name,
                       [DEFAULT_QOS] if qos is None else qos,
                       msg_definitions.type_hash(type_name) if type_hash is None else type_hash)
            self._topics[topic] = t
            self._cids[topic] = t.id
            if self._writer is not None:
                self._writer.add_schema(schema[0], schema[1])
                self._writer.add_channel(t.id, t.record)
        except (OSError, ValueError) as exc:
            self._fail(exc, 'cannot add topic')

    def write(self, topic: str, type_name: str, cdr_bytes: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Record one serialized (CDR) message; log_time_ns is the simulation time stamp."""
        w = self._writer
        if w is None:
            return
        cid = self._cids.get(topic)
        if cid is None:
            self.add_topic(topic, type_name)
            cid = self._cids.get(topic)
            w = self._writer
            if cid is None or w is None:
                return
        try:
            if self.split_duration_ns:
                if self._file_start == INT64_MAX:
                    self._file_start = log_time_ns
                elif log_time_ns - self._file_start > self.split_duration_ns:
                    self._split()
                    w = self._open_writer()
                    self._file_start = log_time_ns
            # McapFileWriter.add_message, inlined: this is the hot path
            buf = w.buf
            idx = w.chunk_index.get(cid)
            if idx is None:
                idx = w.chunk_index[cid] = bytearray()
            idx += INDEX_ENTRY.pack(log_time_ns, len(buf))
            buf += MESSAGE_RECORD_HEAD.pack(
                OP_MESSAGE, 22 + len(cdr_bytes), cid, 0, log_time_ns,
                log_time_ns if publish_time_ns is None else publish_time_ns)
            buf += cdr_bytes
            if log_time_ns < w.chunk_start:
                w.chunk_start = log_time_ns
            if log_time_ns > w.chunk_end:
                w.chunk_end = log_time_ns
            self.messages_written += 1
            if len(buf) >= self.chunk_size or w._error is not None or \
                    _monotonic() - w.chunk_opened >= self.chunk_duration:
                self._flush()       # also raises what failed on the writer thread
        except (OSError, ValueError) as exc:
            self._fail(exc, 'cannot write')

    def write_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP Metadata record now (string keys and values)."""
        if self._writer is None:
            return
        data = {str(k): str(v) for k, v in data.items()}
        try:
            self._writer.add_metadata(name, data)
            if self.messages_written == 0:
                self._sticky.append((name, data))
        except (OSError, ValueError) as exc:
            self._fail(exc, 'cannot write metadata')

    def flush(self) -> None:
        """Hand the open chunk to the writer thread now (e.g. from a timer when messages pause)."""
        if self._writer is not None:
            try:
                self._flush()
            except (OSError, ValueError) as exc:
                self._fail(exc, 'cannot write')

    def poll(self) -> None:
        """Write the open chunk if it is older than chunk_duration, and take up a failure of the
        writer thread (cheap; call it anytime)."""
        w = self._writer
        if w is not None and (w._error is not None or w.buf and
                              time.monotonic() - w.chunk_opened >= self.chunk_duration):
            self.flush()

    def close(self) -> None:
        """Finalise the current file and write metadata.yaml. Safe to call twice."""
        if self.closed:
            return
        self.closed = True
        if self._writer is None:
            self._unlock()
            return
        try:
            self._close_file()
            write_metadata_yaml(self.path, self.bag_metadata())
        except (OSError, ValueError) as exc:
            self._fail(exc, 'cannot finalise bag')
        self._unlock()

    def _unlock(self) -> None:
        if self._lock_fd is not None:
            lock.release(self._lock_fd, self.path)
            self._lock_fd = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def bag_metadata(self) -> dict:
        live = self._writer.channel_counts if self._writer is not None else {}
        topics = [{'name': t.name, 'type': t.type, 'serialization_format': 'cdr',
                   'offered_qos_profiles': t.qos, 'type_description_hash': t.hash,
                   'message_count': t.count + live.get(t.id, 0)}
                  for t in self._topics.values()]
        return bag_metadata(topics=topics, files=self._files, ros_distro=self.ros_distro,
                            custom_data=self.custom_data)

    # -- internals
    def _open_writer(self) -> McapFileWriter:
        """The open file's writer: the internals below run only between open and close."""
        assert self._writer is not None, 'the bag file is not open'
        return self._writer

    def _flush(self) -> None:
        w = self._open_writer()
        w.flush_chunk()
        if self.split_size and w.size_bound >= self.split_size:
            w.drain()       # the split needs the compressed size: wait only near the limit
            if w.pos >= self.split_size:
                self._split()

    def _open_file(self) -> None:
        fname = f'{self.name}_{len(self._files)}.mcap'
        self._writer = McapFileWriter(os.path.join(self.path, fname), chunk_size=self.chunk_size,
                                      compression=self.compression,
                                      level=self.compression_level, fsync=self.fsync,
                                      opener=self._open)
        self._files.append({'path': fname, 'starting_time': INT64_MAX, 'duration': 0,
                            'message_count': 0})
        self._file_start = INT64_MAX
        for name, data in self._sticky:
            self._writer.add_metadata(name, data)
        for t in self._topics.values():
            sid, rec = self._schemas[t.type]
            self._writer.add_schema(sid, rec)
            self._writer.add_channel(t.id, t.record)

    def _close_file(self) -> None:
        w = self._open_writer()
        w.flush_chunk()
        info = self._files[-1]
        info['message_count'] = w.message_count
        if w.message_count:
            info['starting_time'] = w.start
            info['duration'] = w.end - w.start
        w.close(to_yaml(self.bag_metadata()))
        self._costs.merge(w.chunk_costs)
        for t in self._topics.values():
            t.count += w.channel_counts.get(t.id, 0)
        self._writer = None

    def _split(self) -> None:
        self._close_file()
        self._open_file()

    @staticmethod
    def _open(path: str):
        return open_new(path)

    def _fail(self, exc: BaseException, what: str) -> None:
        detail = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        where = getattr(exc, 'filename', None) or self.path
        self.error = f'recording stopped: {what} {where}: {detail}'.replace('\n', ' ')
        if self._writer is not None:
            self._writer.abandon()
        self._writer = None
        self._unlock()       # recording stopped: the bag is no longer live
