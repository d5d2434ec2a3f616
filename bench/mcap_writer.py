#!/usr/bin/env python3
"""The mcap library's writer against vehicle_sim's Recorder, side by side in one process
(the mcap library is used where it does the job).

    .venv/bin/python bench/mcap_writer.py                 # 2 M Float64 / 100 k node frames
    .venv/bin/python bench/mcap_writer.py --quick         # a smoke run
    .venv/bin/python bench/mcap_writer.py --old main      # also the Recorder of git rev `main`

Figures, best of --repeat, rounds alternating between the writers:
* writer throughput, Float64 only and the node's per-frame mix (as bench/bag.py): the Recorder
  (its records built by mcap.records, the hot path's Message and MessageIndex hand-written,
  compression on its writer thread), the Recorder of an older git revision (--old: the fully
  hand-written one), and mcap.writer.Writer used directly (zstd, 1 MiB chunks: its defaults);
* the longest single call on the caller's thread (a stall: for mcap.writer.Writer the chunk's
  compression and index writing happen inside add_message);
* the hot path alone, per message into a chunk buffer: struct.pack into a bytearray (the
  Recorder) vs mcap.records.Message + mcap's ChunkBuilder (what Writer.add_message does); and a
  chunk's message index for 1 MiB of Float64: packed pairs (the Recorder) vs
  mcap.records.MessageIndex.write (that one runs on the writer thread, holding the GIL).
"""
from __future__ import annotations

import argparse
import os
import pathlib
import shutil
import struct
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'bench'))
sys.path.insert(0, str(ROOT / 'test' / 'bags'))

from mcap._chunk_builder import ChunkBuilder  # noqa: E402
from mcap.data_stream import RecordBuilder  # noqa: E402
from mcap.records import Message, MessageIndex  # noqa: E402
from mcap.writer import CompressionType, Writer  # noqa: E402

from bag import recorder_at  # noqa: E402
from vehicle_sim import msg_definitions  # noqa: E402
from vehicle_sim.bags.writer import Recorder  # noqa: E402


def streams(n_float: int, n_frames: int):
    from helpers_bag import cdr_float64
    data = [cdr_float64(i * 0.001) for i in range(1000)]
    out = {'Float64 only': [('/yaw_rate', 'std_msgs/msg/Float64', data[i % 1000], i * 1_000_000)
                            for i in range(n_float)]}
    try:
        from bag import _frame_messages
        frame = _frame_messages()
    except ImportError:
        return out
    out['node frame mix'] = [(topic, typ, cdr, i * 10_000_000)
                             for i in range(n_frames) for topic, typ, cdr in frame]
    return out


def run_recorder(cls, path: str, msgs) -> tuple[float, float, int]:
    rec = cls(path)
    worst = 0.0
    clock = time.perf_counter
    t0 = clock()
    for topic, typ, cdr, t in msgs:
        a = clock()
        rec.write(topic, typ, cdr, t)
        d = clock() - a
        if d > worst:
            worst = d
    rec.close()
    dt = clock() - t0
    assert rec.error is None, rec.error
    return dt, worst, sum(os.path.getsize(f) for f in rec.files)


def run_library(path: str, msgs) -> tuple[float, float, int]:
    """mcap.writer.Writer as documented: its zstd chunks, its indexes, synchronous."""
    worst = 0.0
    clock = time.perf_counter
    t0 = clock()
    with open(path, 'wb') as fh:
        w = Writer(fh, compression=CompressionType.ZSTD, enable_data_crcs=True)
        w.start(profile='ros2', library='bench')
        cids = {}
        for topic, typ, cdr, t in msgs:
            a = clock()
            cid = cids.get(topic)
            if cid is None:
                enc, text = msg_definitions.definition(typ)
                sid = w.register_schema(typ, enc, text.encode())
                cid = cids[topic] = w.register_channel(topic, 'cdr', sid)
            w.add_message(cid, t, cdr, t)
            d = clock() - a
            if d > worst:
                worst = d
        w.finish()
        fh.flush()
        os.fsync(fh.fileno())
    return clock() - t0, worst, os.path.getsize(path)


def hot_path(n: int) -> tuple[float, float]:
    """Seconds per message into a 1 MiB chunk buffer: struct.pack (the Recorder's write()) vs
    Message + ChunkBuilder.add_message (mcap.writer.Writer.add_message's chunk path)."""
    from helpers_bag import cdr_float64
    data = cdr_float64(0.5)
    msg, idx_s = struct.Struct('<BQHIQQ'), struct.Struct('<QQ')
    t0 = time.perf_counter()
    buf, index = bytearray(), {}
    for i in range(n):
        ix = index.get(1)
        if ix is None:
            ix = index[1] = bytearray()
        ix += idx_s.pack(i, len(buf))
        buf += msg.pack(5, 22 + len(data), 1, 0, i, i)
        buf += data
        if len(buf) >= 1 << 20:
            buf, index = bytearray(), {}
    hand = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    cb = ChunkBuilder()
    for i in range(n):
        cb.add_message(Message(channel_id=1, log_time=i, data=data, publish_time=i, sequence=0))
        if cb.count >= 1 << 20:
            cb.reset()
    lib = (time.perf_counter() - t0) / n
    return hand, lib


def message_index(entries: int) -> tuple[float, float]:
    pairs = [(i, 39 * i) for i in range(entries)]
    packed = bytearray()
    idx_s = struct.Struct('<QQ')
    for t, o in pairs:
        packed += idx_s.pack(t, o)
    from vehicle_sim.bags.writer import message_index_record
    t0 = time.perf_counter()
    a = message_index_record(1, bytes(packed))
    hand = time.perf_counter() - t0
    t0 = time.perf_counter()
    rb = RecordBuilder()
    MessageIndex(channel_id=1, records=pairs).write(rb)
    b = rb.end()
    lib = time.perf_counter() - t0
    assert a == b, 'the hand-written MessageIndex differs from mcap.records.MessageIndex'
    return hand, lib


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--quick', action='store_true', help='small sizes (smoke run)')
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--old', metavar='REV', help='also time the Recorder of this git revision')
    args = ap.parse_args()
    n_float, n_frames = (200_000, 10_000) if args.quick else (2_000_000, 100_000)
    writers = {'Recorder (this tree)': lambda p, m: run_recorder(Recorder, p, m)}
    if args.old:
        old = recorder_at(args.old)
        writers[f'Recorder at {args.old}'] = lambda p, m: run_recorder(old, p, m)
    writers['mcap.writer.Writer'] = lambda p, m: run_library(p + '.mcap', m)
    print(f'python {sys.version.split()[0]}, {os.cpu_count()} cores, load average '
          f'{os.getloadavg()[0]:.2f}, bench/mcap_writer.py {" ".join(sys.argv[1:])}')
    tmp = tempfile.mkdtemp(prefix='vehicle_sim_bench_')
    try:
        for label, msgs in streams(n_float, n_frames).items():
            best = {}
            for r in range(args.repeat):
                for name, fn in writers.items():
                    path = os.path.join(tmp, f'{len(best)}_{r}_{abs(hash(name))}')
                    dt, worst, size = fn(path, msgs)
                    shutil.rmtree(path, ignore_errors=True)
                    if name not in best or dt < best[name][0]:
                        best[name] = (dt, worst, size)
            for name, (dt, worst, size) in best.items():
                print(f'{label:15s} {name:28s} {len(msgs) / dt:>11,.0f} messages/s  '
                      f'longest call {worst * 1e3:7.2f} ms  {size / 2**20:6.1f} MiB')
        n = 100_000 if args.quick else 1_000_000
        hand, lib = hot_path(n)
        print(f'hot path per message into a chunk: struct.pack {hand * 1e6:.2f} us, '
              f'mcap Message + ChunkBuilder {lib * 1e6:.2f} us ({lib / hand:.1f}x)')
        hand, lib = message_index(26_886)       # 1 MiB of Float64 messages (39 B each)
        print(f'message index of a 1 MiB Float64 chunk (26,886 entries): packed pairs '
              f'{hand * 1e3:.2f} ms, mcap MessageIndex.write {lib * 1e3:.2f} ms (same bytes)')
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f'load average at the end {os.getloadavg()[0]:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
