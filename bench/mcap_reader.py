#!/usr/bin/env python3
"""The mcap library against vehicle_sim's hand-written MCAP code, side by side in one process, on
the 10-minute, 100 Hz bag of bench/bag.py (the mcap library is used where it does the job).

    .venv/bin/python bench/mcap_reader.py              # 10 min bag (480 k messages)
    .venv/bin/python bench/mcap_reader.py --minutes 1  # a quick check

Figures (best of --repeat):
* open: BagReader(bag) (summary parsed by mcap's record classes) vs mcap's own
  SeekingReader.get_summary();
* every message: BagReader.messages() (chunks broken up by mcap.reader.breakup_chunk) vs mcap's
  SeekingReader.iter_messages() vs the hand-written chunk loop BagReader had before;
* the columns `check` needs (every primitive field of every output topic): BagReader.tables()
  (hand-written: message indexes + one numpy gather per chunk, no per-message Python) vs the
  same columns built from mcap's iter_messages() (one Python object per message, then
  np.frombuffer). This decides whether check can use the library and stay within its target
  (check of this bag <= 10 s).
"""
from __future__ import annotations

import argparse
import os
import pathlib
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'bench'))

from bag import make_long_bag  # noqa: E402
from mcap.reader import make_reader  # noqa: E402

from vehicle_sim.bags.cdr import columns  # noqa: E402
from vehicle_sim.bags.mcap import MESSAGE_HEAD, OP_MESSAGE, iter_records  # noqa: E402
from vehicle_sim.bags.reader import BagReader, Message  # noqa: E402


def best(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def hand_messages(bag: BagReader) -> int:
    """BagReader.messages() as it was before (hand-written record loop), counting messages."""
    n = 0
    for f, c in bag._chunks():  # noqa: SLF001
        data = f.chunk_data(c)
        batch = []
        for op, a, b in iter_records(data):
            if op != OP_MESSAGE:
                continue
            cid, _, log, pub = MESSAGE_HEAD.unpack_from(data, a)
            batch.append((log, len(batch), cid, pub, a + MESSAGE_HEAD.size, b))
        batch.sort(key=lambda m: (m[0], m[1]))
        for log, _, cid, pub, a, b in batch:
            Message(f.channels[cid].topic, '', log, pub, data[a:b])
            n += 1
    return n


def mcap_files(path: str) -> list[str]:
    return sorted(os.path.join(path, f) for f in os.listdir(path) if f.endswith('.mcap'))


def mcap_messages(path: str) -> int:
    n = 0
    for name in mcap_files(path):
        with open(name, 'rb') as fh:
            for _ in make_reader(fh).iter_messages(log_time_order=False):
                n += 1
    return n


def mcap_tables(path: str, bag: BagReader, topics: list[str]) -> dict:
    """The columns of tables(), from mcap's messages (rows joined, then the same CDR gather)."""
    rows: dict[str, list] = {t: [] for t in topics}
    times: dict[str, list] = {t: [] for t in topics}
    for name in mcap_files(path):
        with open(name, 'rb') as fh:
            for _, channel, message in make_reader(fh).iter_messages(topics=topics,
                                                                      log_time_order=False):
                rows[channel.topic].append(message.data)
                times[channel.topic].append(message.log_time)
    out = {}
    for t in topics:
        size = len(rows[t][0])
        if any(len(r) != size for r in rows[t]):
            continue          # variable-size messages: not a table
        block = np.frombuffer(b''.join(rows[t]), dtype=np.uint8).reshape(-1, size)
        out[t] = (np.array(times[t], dtype=np.int64), columns(bag.schema(t), block))
    return out


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Bit for bit (NaN included); object columns (strings) element by element."""
    if a.dtype == object or b.dtype == object:
        return a.tolist() == b.tolist()
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--minutes', type=float, default=10.0)
    ap.add_argument('--repeat', type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, 'long')
        n, dt = make_long_bag(path, args.minutes, 100.0)
        print(f'bag: {args.minutes:g} min at 100 Hz, {n:,} messages (written in {dt:.1f} s); '
              f'load average {os.getloadavg()[0]:.2f}; best of {args.repeat}')

        def mcap_summary():
            for name in mcap_files(path):
                with open(name, 'rb') as fh:
                    make_reader(fh).get_summary()
        t, _ = best(lambda: BagReader(path).close(), args.repeat)
        print(f'open: BagReader(bag) (summary, metadata, topics) {t * 1e3:8.1f} ms', end='   ')
        t, _ = best(mcap_summary, args.repeat)
        print(f'mcap SeekingReader.get_summary alone {t * 1e3:8.1f} ms')
        with BagReader(path) as bag:
            t1, n1 = best(lambda: sum(1 for _ in bag.messages()), args.repeat)
            t2, n2 = best(lambda: mcap_messages(path), args.repeat)
            t3, n3 = best(lambda: hand_messages(bag), args.repeat)
            assert n1 == n2 == n3 == n, (n1, n2, n3, n)
            print(f'every message     BagReader.messages (mcap breakup_chunk) {t1:6.2f} s   '
                  f'mcap iter_messages {t2:6.2f} s   hand-written loop (before) {t3:6.2f} s')
            topics = [t for t, info in bag.topics.items() if info.type.startswith(
                ('std_msgs/msg/Float64', 'nav_msgs', 'sensor_msgs'))]
            t4, tabs = best(lambda: bag.tables(topics), args.repeat)
            t5, mtabs = best(lambda: mcap_tables(path, bag, topics), args.repeat)
            same = all(np.array_equal(tabs[t].times, mtabs[t][0]) and all(
                _same(tabs[t].columns[k], mtabs[t][1][k])
                for k in tabs[t].columns) for t in mtabs)
            print(f'check columns     BagReader.tables (hand-written) {t4:6.2f} s   '
                  f'from mcap iter_messages {t5:6.2f} s   ({len(mtabs)} topics, '
                  f'{"identical" if same else "DIFFERENT"})')


if __name__ == '__main__':
    main()
