"""One MCAP file written beside its caller (no rclpy): `McapFileWriter` chunks the messages,
indexes them, keeps the statistics and writes the summary; the closed chunks are compressed,
written and fsynced on the file's own writer thread, so a real-time caller does not wait for the
disk. `Recorder` (vehicle_sim.bags.writer) writes a bag's files through it, and `vehicle_sim_bag
recover` its rewritten ones. The records themselves come from vehicle_sim.bags.mcap.
"""
from __future__ import annotations

import os
import queue
import threading
import time
import zlib
from typing import Mapping

from mcap.records import (Chunk, ChunkIndex, DataEnd, Footer, MetadataIndex, Statistics,
                          SummaryOffset)

from ..threads import name_os_thread
from .mcap import (INDEX_ENTRY, MAGIC, MESSAGE_RECORD_HEAD, OP_CHANNEL, OP_CHUNK_INDEX,
                   OP_MESSAGE, OP_METADATA_INDEX, OP_SCHEMA, OP_STATISTICS, encode,
                   header_record, message_index_record, metadata_record)
from .metadata import INT64_MAX


class ChunkCosts:
    """What closing chunks cost the writer thread: count, wall and thread-CPU seconds (sum and
    largest), uncompressed and compressed bytes. Written by the writer thread only."""

    __slots__ = ('chunks', 'wall', 'cpu', 'wall_max', 'cpu_max', 'raw', 'compressed')

    def __init__(self):
        self.chunks = 0
        self.wall = self.cpu = self.wall_max = self.cpu_max = 0.0
        self.raw = self.compressed = 0

    def add(self, wall: float, cpu: float, raw: int, compressed: int) -> None:
        self.chunks += 1
        self.wall += wall
        self.cpu += cpu
        self.wall_max = max(self.wall_max, wall)
        self.cpu_max = max(self.cpu_max, cpu)
        self.raw += raw
        self.compressed += compressed

    def merge(self, other: 'ChunkCosts') -> None:
        self.chunks += other.chunks
        self.wall += other.wall
        self.cpu += other.cpu
        self.wall_max = max(self.wall_max, other.wall_max)
        self.cpu_max = max(self.cpu_max, other.cpu_max)
        self.raw += other.raw
        self.compressed += other.compressed


QUEUE_DEPTH = 4     # closed chunks waiting for the writer thread; then the caller blocks


def _uncompressed(data: bytes | bytearray | memoryview) -> bytes:
    """A chunk stored as it is (compression '')."""
    return bytes(data)


class McapFileWriter:
    """One MCAP file: chunking, indexes, statistics, summary. Raises OSError on I/O failure.

    The caller's thread only appends to the open chunk (``buf``, ``chunk_index``); a closed chunk
    is handed to the file's writer thread, which computes its CRC, compresses it, writes it with
    its message indexes and fsyncs the file. zstd (and zlib.crc32) release the GIL, so this runs
    beside the caller on another core: in the node the caller is the pacing thread, where the
    compression once a second was the remaining publish jitter of recording.

    Every record after the header goes through the thread's queue, so the file holds the same
    records in the same order as if each were written at once; what depends on file offsets (the
    data CRC, chunk and metadata indexes, ``pos``) is built on the writer thread and read by the
    caller only after :meth:`drain` or :meth:`close`. Message counts and time ranges are kept by
    the caller. The queue holds QUEUE_DEPTH chunks: when the disk is slower than the producer,
    the producer blocks rather than drop anything or grow without bound. A closed chunk still in
    the queue is lost with the process, like the open one; normally the queue is empty (a 1 MiB
    chunk takes a few ms). An exception on the writer thread is kept and raised by the caller's
    next flush_chunk(), add_metadata(), drain() or close(); the thread then writes nothing more.
    ``chunk_costs`` (:class:`ChunkCosts`) sums what each chunk close cost the writer thread
    (wall and thread CPU time, bytes in and out): bench/chunk_sweep.py reads it.
    """

    def __init__(self, path: str, *, chunk_size: int = 1 << 20, compression: str = 'zstd',
                 level: int = 1, fsync: bool = True, opener=None):
        self.path = path
        self.chunk_size = chunk_size
        self.compression = compression
        self.fsync = fsync
        if compression == 'zstd':
            import zstandard
            self._compress = zstandard.ZstdCompressor(level=level).compress
        elif compression == 'lz4':
            import lz4.frame
            self._compress = lz4.frame.compress
        elif compression == '':
            self._compress = _uncompressed
        else:
            raise ValueError(f'unknown chunk compression {compression!r}')
        self._fh = (opener or open_new)(path)
        if fsync:
            _fsync_dir(os.path.dirname(path) or '.')
        # writer-thread side (the caller reads them only when the queue is drained)
        self.pos = 0
        self._crc = 0
        self.chunk_indexes: list[ChunkIndex] = []
        self.metadata_indexes: list[MetadataIndex] = []
        self.chunk_costs = ChunkCosts()
        # caller side
        self.schemas: dict[int, bytes] = {}         # id -> schema record
        self.channels: dict[int, bytes] = {}        # id -> channel record
        self.metadata_count = 0
        self.channel_counts: dict[int, int] = {}
        self.message_count = 0
        self.start = INT64_MAX
        self.end = 0
        self._new_chunk()
        self._write(MAGIC + header_record())
        # upper bound of pos once the queue is written: Recorder's size split waits for the exact
        # pos only when this bound reaches the limit
        self.size_bound = self.pos
        self._queue: queue.Queue = queue.Queue(QUEUE_DEPTH)
        self._error: OSError | None = None
        self._dropping = False
        self._thread = threading.Thread(target=self._run, name='bag_writer', daemon=True)
        self._thread.start()

    # -- writer thread
    def _run(self) -> None:
        name_os_thread(b'bag_writer')
        while True:
            job = self._queue.get()
            try:
                if job is None:
                    return
                if self._error is None and not self._dropping:
                    job[0](*job[1])
            except Exception as exc:    # noqa: BLE001 - kept for the caller, never a traceback
                self._error = exc if isinstance(exc, OSError) else OSError(str(exc))
            finally:
                self._queue.task_done()

    def _write(self, blob: bytes) -> None:
        self._fh.write(blob)
        self._crc = zlib.crc32(blob, self._crc)
        self.pos += len(blob)

    def _write_chunk(self, data: bytearray, chunk_index: dict[int, bytearray], start: int,
                     end: int) -> None:
        """The chunk record, then its message indexes; its chunk index for the summary."""
        t0, c0 = time.perf_counter(), time.thread_time()
        crc = zlib.crc32(data)
        compressed = self._compress(data)
        chunk = encode(Chunk(message_start_time=start, message_end_time=end,
                             uncompressed_size=len(data), uncompressed_crc=crc,
                             compression=self.compression, data=compressed))
        chunk_offset = self.pos
        parts = [chunk]
        offsets = {}
        at = chunk_offset + len(chunk)
        for cid in sorted(chunk_index):
            rec = message_index_record(cid, bytes(chunk_index[cid]))
            offsets[cid] = at
            at += len(rec)
            parts.append(rec)
        self.chunk_indexes.append(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_offset,
            chunk_length=len(chunk), message_index_offsets=offsets,
            message_index_length=at - chunk_offset - len(chunk), compression=self.compression,
            compressed_size=len(compressed), uncompressed_size=len(data)))
        self._write(b''.join(parts))
        self._fh.flush()
        if self.fsync:
            os.fsync(self._fh.fileno())
        self.chunk_costs.add(time.perf_counter() - t0, time.thread_time() - c0, len(data),
                             len(compressed))

    def _write_metadata(self, name: str, rec: bytes) -> None:
        self.metadata_indexes.append(MetadataIndex(offset=self.pos, length=len(rec), name=name))
        self._write(rec)
        self._fh.flush()

    # -- caller thread
    def _check(self) -> None:
        """Raise, on the caller's thread, what failed on the writer thread."""
        if self._error is not None:
            raise self._error

    def _put(self, fn, *args) -> None:
        self._check()
        self._queue.put((fn, args))

    def drain(self) -> None:
        """Wait until the writer thread has written everything handed to it."""
        self._queue.join()
        self._check()
        self.size_bound = self.pos

    def _new_chunk(self) -> None:
        self.buf = bytearray()
        self.chunk_start = INT64_MAX
        self.chunk_end = 0
        self.chunk_index: dict[int, bytearray] = {}
        self.chunk_opened = time.monotonic()

    def add_schema(self, sid: int, rec: bytes) -> None:
        if sid not in self.schemas:
            self.schemas[sid] = rec
            self.buf += rec

    def add_channel(self, cid: int, rec: bytes) -> None:
        if cid not in self.channels:
            self.channels[cid] = rec
            self.buf += rec

    def add_message(self, cid: int, seq: int, log_time: int, publish_time: int,
                    data: bytes) -> None:
        buf = self.buf
        idx = self.chunk_index.get(cid)
        if idx is None:
            idx = self.chunk_index[cid] = bytearray()
        idx += INDEX_ENTRY.pack(log_time, len(buf))
        buf += MESSAGE_RECORD_HEAD.pack(OP_MESSAGE, 22 + len(data), cid, seq, log_time,
                                        publish_time)
        buf += data
        if log_time < self.chunk_start:
            self.chunk_start = log_time
        if log_time > self.chunk_end:
            self.chunk_end = log_time

    def add_metadata(self, name: str, metadata: Mapping[str, str]) -> None:
        rec = metadata_record(name, metadata)
        self._put(self._write_metadata, name, rec)
        self.metadata_count += 1
        self.size_bound += len(rec)

    def flush_chunk(self) -> None:
        """Hand the open chunk (if any) to the writer thread and open a new one."""
        if not self.buf:
            self.chunk_opened = time.monotonic()
            self._check()
            return
        data, chunk_index = self.buf, self.chunk_index
        start = self.chunk_start if chunk_index else 0
        end = self.chunk_end if chunk_index else 0
        self._put(self._write_chunk, data, chunk_index, start, end)
        for cid, entries in chunk_index.items():
            n = len(entries) // 16
            self.channel_counts[cid] = self.channel_counts.get(cid, 0) + n
            self.message_count += n
        if chunk_index:
            self.start = min(self.start, start)
            self.end = max(self.end, end)
        # compressBound of zstd and lz4 < n + n/128 + 1024 (this also covers the chunk header)
        self.size_bound += len(data) + len(data) // 128 + 1024 + sum(
            len(e) + 15 for e in chunk_index.values())
        self._new_chunk()

    def _stop(self) -> None:
        self._queue.put(None)
        self._thread.join()

    def close(self, rosbag2_metadata: str | None = None) -> None:
        self.flush_chunk()
        if rosbag2_metadata is not None:
            self.add_metadata('rosbag2', {'serialized_metadata': rosbag2_metadata})
        self._stop()
        self._check()
        self._write(encode(DataEnd(data_section_crc=self._crc)))
        summary_start = self.pos
        groups = []
        out = bytearray()

        def group(opcode, records: list[bytes]):
            if records:         # an empty group gets no summary offset (as rosbag2 writes it)
                groups.append(SummaryOffset(group_opcode=opcode,
                                            group_start=summary_start + len(out),
                                            group_length=sum(len(r) for r in records)))
                for r in records:
                    out.extend(r)

        group(OP_SCHEMA, [self.schemas[k] for k in sorted(self.schemas)])
        group(OP_CHANNEL, [self.channels[k] for k in sorted(self.channels)])
        has = self.message_count > 0
        group(OP_STATISTICS, [encode(Statistics(
            message_count=self.message_count, schema_count=len(self.schemas),
            channel_count=len(self.channels), attachment_count=0,
            metadata_count=self.metadata_count, chunk_count=len(self.chunk_indexes),
            message_start_time=self.start if has else 0, message_end_time=self.end if has else 0,
            channel_message_counts=dict(sorted(self.channel_counts.items()))))])
        group(OP_CHUNK_INDEX, [encode(c) for c in self.chunk_indexes])
        group(OP_METADATA_INDEX, [encode(m) for m in self.metadata_indexes])
        summary_offset_start = summary_start + len(out)
        out += encode(*groups)
        # the summary CRC covers the footer up to its own field
        footer_head = encode(Footer(summary_start=summary_start,
                                    summary_offset_start=summary_offset_start,
                                    summary_crc=0))[:-4]
        footer = encode(Footer(summary_start=summary_start,
                               summary_offset_start=summary_offset_start,
                               summary_crc=zlib.crc32(footer_head, zlib.crc32(out))))
        self._fh.write(bytes(out) + footer + MAGIC)
        self._fh.flush()
        if self.fsync:
            os.fsync(self._fh.fileno())
        self._fh.close()

    def abandon(self) -> None:
        """Stop the writer thread (dropping what it has not written) and close the file."""
        self._dropping = True
        self._stop()
        try:
            self._fh.close()
        except OSError:
            pass


def open_new(path: str):
    return open(path, 'xb', buffering=0)


def _fsync_dir(path: str) -> None:
    """Make a new directory entry durable (power loss); best effort."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
