#!/usr/bin/env python3
"""What a chunk close costs the recorder's writer thread, per chunk compression and chunk
duration, on what the node records at physics 1 kHz / publish 100 Hz (recording must
not cost the receiver its jitter).

    .venv/bin/python bench/chunk_sweep.py               # 60 s of node data per setting
    .venv/bin/python bench/chunk_sweep.py --seconds 20  # quicker

The messages are those of a 60 s Session run at 100 Hz (every output and input topic, an input
change every 2 s; recorded with bench/bag.py's make_long_bag and read back in log order). Each
setting replays them into a Recorder and closes a chunk every `chunk_duration` seconds of log
time, as the node does in real time (its chunks close by wall-clock age; at 100 Hz they never
reach chunk_size). Per setting, from the writer thread's own clocks (Recorder.chunk_costs:
perf_counter and thread_time around CRC, compression, record encoding, write and fsync):

* the burst of one chunk close: its wall time and its thread CPU time (median and largest);
* the writer thread's CPU per second of recording (the average load the burst adds);
* bytes on disk per second of recording, and the compression ratio;
* what the chunk close costs the caller's thread (Recorder.flush(): hand the chunk over).

Thread CPU time counts only this thread's work, so it is far less disturbed by other processes
than wall time; the wall figures include fsync (the disk) and preemption under load. The same
chunks through mcap.writer.Writer (its zstd, level fixed) are timed too: there the chunk's
compression and index writing run inside add_message, on the caller's (the pacing) thread.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import shutil
import statistics
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'bench'))
sys.path.insert(0, str(ROOT / 'test' / 'bags'))

from mcap.writer import CompressionType, Writer  # noqa: E402

from bag import make_long_bag  # noqa: E402
from vehicle_sim import msg_definitions  # noqa: E402
from vehicle_sim.bags.reader import BagReader  # noqa: E402
from vehicle_sim.bags.writer import Recorder  # noqa: E402

SETTINGS = [  # (label, compression, level)
    ('zstd 1', 'zstd', 1), ('zstd 3', 'zstd', 3), ('zstd 9', 'zstd', 9),
    ('lz4', 'lz4', 0), ('none', '', 0)]
DURATIONS = (0.25, 0.5, 1.0, 2.0)


def node_messages(tmp: str, seconds: float) -> list:
    bag = os.path.join(tmp, 'node')
    make_long_bag(bag, seconds / 60.0, 100.0)
    with BagReader(bag) as b:
        msgs = [(m.topic, m.type, m.data, m.log_time) for m in b.messages()]
    msgs.sort(key=lambda m: m[3])
    return msgs


def replay(path: str, msgs, compression: str, level: int, chunk_duration: float):
    """Returns (per chunk close: the writer thread's (wall, cpu) and the caller's wall),
    ChunkCosts, bytes on disk."""
    rec = Recorder(path, chunk_duration=1e9, compression=compression,
                   compression_level=level or 3, fsync=True)
    step = int(chunk_duration * 1e9)
    next_close = msgs[0][3] + step
    per_chunk, caller = [], []
    last = None
    for topic, typ, data, t in msgs:
        if t >= next_close:
            t0 = time.perf_counter()
            rec.flush()                  # what the caller's thread spends on a chunk close
            caller.append(time.perf_counter() - t0)
            rec._writer.drain()          # noqa: SLF001 - one chunk at a time, for its own figure
            c = rec.chunk_costs
            if last is not None:
                per_chunk.append((c.wall - last.wall, c.cpu - last.cpu))
            last = c
            next_close += step
        rec.write(topic, typ, data, t)
    rec.close()
    assert rec.error is None, rec.error
    return per_chunk, caller, rec.chunk_costs, sum(os.path.getsize(f) for f in rec.files)


def library_chunk_close(path: str, msgs, chunk_duration: float) -> list:
    """mcap.writer.Writer.flush() per chunk (zstd): the time the caller's thread spends."""
    step = int(chunk_duration * 1e9)
    next_close = msgs[0][3] + step
    out = []
    with open(path, 'wb') as fh:
        w = Writer(fh, compression=CompressionType.ZSTD, chunk_size=1 << 30)
        w.start(profile='ros2', library='bench')
        cids = {}
        for topic, typ, data, t in msgs:
            if t >= next_close:
                t0, c0 = time.perf_counter(), time.thread_time()
                w.flush()
                os.fsync(fh.fileno())
                out.append((time.perf_counter() - t0, time.thread_time() - c0))
                next_close += step
            cid = cids.get(topic)
            if cid is None:
                enc, text = msg_definitions.definition(typ)
                cid = cids[topic] = w.register_channel(
                    topic, 'cdr', w.register_schema(typ, enc, text.encode()))
            w.add_message(cid, t, data, t)
        w.finish()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seconds', type=float, default=60.0, help='node data per setting, s')
    args = ap.parse_args()
    print(f'python {sys.version.split()[0]}, {os.cpu_count()} cores, load average '
          f'{os.getloadavg()[0]:.2f}, bench/chunk_sweep.py {" ".join(sys.argv[1:])}')
    tmp = tempfile.mkdtemp(prefix='vehicle_sim_bench_')
    try:
        msgs = node_messages(tmp, args.seconds)
        raw = sum(len(m[2]) for m in msgs)
        span = (msgs[-1][3] - msgs[0][3]) * 1e-9
        print(f'{len(msgs):,} messages in {span:.1f} s of log time ({len(msgs) / span:,.0f}/s, '
              f'{raw / span / 1024:.1f} KiB/s of CDR)')
        print(f'{"setting":8s} {"chunk":>6s} | {"burst wall ms":>17s} | {"burst CPU ms":>17s} | '
              f'{"writer CPU":>10s} | {"on disk":>9s} | ratio | caller ms')
        print(f'{"":8s} {"s":>6s} | {"median":>8s} {"max":>8s} | {"median":>8s} {"max":>8s} | '
              f'{"ms per s":>10s} | {"KiB/s":>9s} |       | median max')
        n = 0
        for duration in DURATIONS:
            for label, comp, level in SETTINGS:
                n += 1
                per_chunk, caller, costs, size = replay(os.path.join(tmp, f'r{n}'), msgs, comp, level,
                                                duration)
                walls = [w for w, _ in per_chunk]
                cpus = [c for _, c in per_chunk]
                print(f'{label:8s} {duration:6.2f} | {1e3 * statistics.median(walls):8.2f} '
                      f'{1e3 * max(walls):8.2f} | {1e3 * statistics.median(cpus):8.2f} '
                      f'{1e3 * max(cpus):8.2f} | {1e3 * costs.cpu / span:10.2f} | '
                      f'{size / span / 1024:9.1f} | {costs.raw / max(1, costs.compressed):5.1f} | '
                      f'{1e3 * statistics.median(caller):.3f} {1e3 * max(caller):.3f}')
            lib = library_chunk_close(os.path.join(tmp, f'lib{n}.mcap'), msgs, duration)
            print(f'{"mcap.writer.Writer zstd (on the caller thread)":26s} {duration:4.2f} s: '
                  f'median {1e3 * statistics.median(w for w, _ in lib):.2f} ms wall, '
                  f'{1e3 * statistics.median(c for _, c in lib):.2f} ms CPU, largest '
                  f'{1e3 * max(w for w, _ in lib):.2f} ms wall per chunk close')
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f'load average at the end {os.getloadavg()[0]:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
