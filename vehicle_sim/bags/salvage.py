"""Salvage scan of one MCAP file for `recover`: every intact record, whatever is damaged around it.

`salvage(path)` reads the file front to back and checks each record: its framing (a known opcode,
a length inside the file); for a chunk also its header, decompression to ``uncompressed_size``,
``uncompressed_crc`` and the framing of every record inside; Metadata, Schema and Channel
records must parse to exactly their length. After a damaged record the scan resynchronises on
the next offset where a record of a checkable kind starts: the summary's chunk and metadata
indexes when the summary is intact (footer and summary CRC), otherwise a byte scan for a
plausible opcode and length followed by a record that passes those checks (a false hit inside
damaged bytes would need a chunk whose CRC matches, or a string map that fills its record exactly).
The skipped bytes are a `Gap`, with what they held when something else says so: the
summary's chunk indexes and statistics, or the message indexes still intact after a damaged chunk.

When the file also has an intact summary, `consistency()` compares it and every message index
with what the data section holds, so a finalised file whose index or summary is wrong is
rewritten as well, not kept.
"""
from __future__ import annotations

import mmap
import re
import struct
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .mcap import (DATA_END_LEN, FOOTER_BODY, FOOTER_LEN, HEAD_LEN, MAGIC, MAGIC_LEN,
                   MESSAGE_HEAD, OP_ATTACHMENT, OP_ATTACHMENT_INDEX, OP_CHANNEL, OP_CHUNK,
                   OP_CHUNK_INDEX, OP_DATA_END, OP_FOOTER, OP_HEADER, OP_MESSAGE,
                   OP_MESSAGE_INDEX, OP_METADATA, OP_METADATA_INDEX, OP_SCHEMA, OP_STATISTICS,
                   OP_SUMMARY_OFFSET, RECORD_HEAD, chunk_records, iter_records, parse_chunk,
                   parse_exact, parse_message_index, read_string)
from .reader import BagError, McapFile

# records that may appear in a data section and are skipped by their framing
_SKIPPED = {OP_CHUNK_INDEX, OP_ATTACHMENT, OP_ATTACHMENT_INDEX, OP_STATISTICS, OP_METADATA_INDEX,
            OP_SUMMARY_OFFSET}
# records a resync can land on: their content is checked, not only their length
_TARGETS = re.compile(b'[' + re.escape(bytes(sorted(
    (OP_SCHEMA, OP_CHANNEL, OP_CHUNK, OP_METADATA, OP_DATA_END)))) + b']')


@dataclass
class Chunk:
    """An intact chunk record."""
    offset: int
    end: int                       # offset just after the chunk record
    start_ns: int
    end_ns: int
    compression: str
    usize: int
    csize: int
    counts: dict                   # channel id -> messages
    index_offsets: dict = field(default_factory=dict)   # channel id -> message index offset
    index_end: int = 0             # offset after the last message index that follows it
    index_problem: str = ''        # why its message indexes do not match (empty: they do)
    _entries: dict = field(default_factory=dict, repr=False)   # cid -> (n, 2) computed

    @property
    def messages(self) -> int:
        return sum(self.counts.values())


@dataclass
class Gap:
    """Bytes the scan could not use, from offset to end."""
    offset: int
    end: int
    reason: str
    may_hold_messages: bool = True
    start_ns: int | None = None    # log time range of what it held, when known
    end_ns: int | None = None
    counts: dict | None = None     # channel id -> messages it held, when known
    tail: bool = False             # runs to the end of the file (cut short)
    metadata: list = field(default_factory=list)     # names of metadata records it held
    chunks: int = 0                # chunks it held (from the summary, else 1 if a chunk
                                   # record starts it)


@dataclass
class Salvage:
    path: str
    size: int = 0
    profile: str = ''
    library: str = ''
    schemas: dict = field(default_factory=dict)      # id -> SchemaInfo
    channels: dict = field(default_factory=dict)     # id -> ChannelInfo
    items: list = field(default_factory=list)        # Chunk or (offset, length, name, dict)
    gaps: list = field(default_factory=list)
    data_end: int | None = None                      # offset of the DataEnd record
    summary: McapFile | None = None                  # the file opened through its summary
    summary_problem: str = ''                        # why it has no usable summary
    repaired: list = field(default_factory=list)     # damage read around with the summary
    borrowed: list = field(default_factory=list)     # channel ids taken from a damaged summary

    @property
    def chunks(self) -> list[Chunk]:
        return [i for i in self.items if isinstance(i, Chunk)]


def _chunk(buf, pos: int, n: int):
    """(Chunk, [(op, record)]) of the chunk record at pos; ValueError if anything is damaged."""
    body = memoryview(buf)[pos + HEAD_LEN:pos + HEAD_LEN + n]
    start, end, usize, crc, comp, payload = parse_chunk(body)
    if 28 + 4 + len(comp.encode()) + 8 + len(payload) != n:
        raise ValueError('chunk payload does not fill its record')
    data = chunk_records(comp, payload, usize, crc)
    inner: list = []
    counts: dict[int, int] = {}
    entries: dict = {}
    for iop, a, b in iter_records(data):
        rb = memoryview(data)[a:b]
        if iop in (OP_SCHEMA, OP_CHANNEL):
            inner.append((iop, parse_exact(iop, rb)))
        elif iop == OP_MESSAGE:
            if b - a < MESSAGE_HEAD.size:
                raise ValueError('message record shorter than its header')
            cid, _, log, _ = MESSAGE_HEAD.unpack_from(data, a)
            counts[cid] = counts.get(cid, 0) + 1
            entries.setdefault(cid, []).append((log, a - HEAD_LEN))
    ch = Chunk(pos, pos + HEAD_LEN + n, start, end, comp, usize, len(payload), counts)
    ch._entries = {cid: np.array(v, dtype=np.uint64).reshape(-1, 2)
                   for cid, v in entries.items()}
    return ch, inner, data


def chunk_messages(path: str, c: Chunk):
    """(channel id, sequence, log time, publish time, data) of every message in the chunk."""
    with open(path, 'rb') as fh:
        fh.seek(c.offset)
        rec = fh.read(c.end - c.offset)
    _, _, usize, crc, comp, payload = parse_chunk(memoryview(rec)[HEAD_LEN:])
    data = chunk_records(comp, payload, usize, crc)
    for iop, a, b in iter_records(data):
        if iop == OP_MESSAGE:
            cid, seq, log, pub = MESSAGE_HEAD.unpack_from(data, a)
            yield cid, seq, log, pub, data[a + MESSAGE_HEAD.size:b]


class _Scanner:
    def __init__(self, buf, size: int, res: Salvage, hints: list[int], limit: int):
        self.buf, self.size, self.res = buf, size, res
        # chunk offset -> record length, from an intact summary (its CRC vouches for them): a
        # chunk whose own opcode or length byte is damaged is still read whole
        f = res.summary
        self.known = {c.offset: c.length for c in f.chunks} if f is not None else {}
        self.hints = hints          # known record offsets from an intact summary
        self.limit = limit          # where the data section ends (summary start, or the size)

    def valid_at(self, p: int) -> bool:
        """Whether a checkable record starts at p."""
        if p + HEAD_LEN > self.limit:
            return False
        op, n = RECORD_HEAD.unpack_from(self.buf, p)
        if p + HEAD_LEN + n > self.limit:
            return False
        try:
            if op == OP_CHUNK:
                _chunk(self.buf, p, n)
            elif op in (OP_SCHEMA, OP_CHANNEL, OP_METADATA):
                parse_exact(op, memoryview(self.buf)[p + HEAD_LEN:p + HEAD_LEN + n])
            elif op == OP_DATA_END:
                return n == 4 and self._data_end_fits(p)
            elif op == OP_MESSAGE_INDEX:
                parse_message_index(self.buf, p, n)
            else:
                return False
        except (ValueError, struct.error, UnicodeDecodeError):
            return False
        return True

    def _data_end_fits(self, p: int) -> bool:
        """A DataEnd is followed by the summary the footer names, or directly by the footer."""
        if self.size < p + DATA_END_LEN + FOOTER_LEN or self.buf[self.size - MAGIC_LEN:self.size] != MAGIC:
            return False
        f = self.size - FOOTER_LEN
        if self.buf[f] != OP_FOOTER:
            return False
        summary_start = FOOTER_BODY.unpack_from(self.buf, f + HEAD_LEN)[0]
        return summary_start == p + DATA_END_LEN or (summary_start == 0 and f == p + DATA_END_LEN)

    def resync(self, start: int, after_record: int | None) -> int | None:
        """The first offset >= start where a checkable record starts (None: none left)."""
        if after_record is not None and after_record < self.limit and self.valid_at(after_record):
            return after_record       # the damaged record's own length was intact
        for h in self.hints:
            if h >= start and self.valid_at(h):
                return h
        for m in _TARGETS.finditer(self.buf, start, self.limit):
            p = m.start()
            if p + HEAD_LEN > self.limit:
                break
            _, n = RECORD_HEAD.unpack_from(self.buf, p)
            if p + HEAD_LEN + n <= self.limit and self.valid_at(p):
                return p
        return None


def salvage(path: str, progress: Callable[[int], None] | None = None) -> Salvage:
    """Scan path; see the module docstring. BagError if it is not an MCAP file at all."""
    res = Salvage(path)
    try:
        res.summary = McapFile(path)
    except BagError as exc:
        res.summary_problem = str(exc).split(': ', 1)[-1]
    hints, limit = [], None
    if res.summary is not None:
        f = res.summary
        hints = sorted([c.offset for c in f.chunks] + [m[0] for m in f.metadata_index] +
                       [f.data_end - DATA_END_LEN])
        limit = f.data_end
        res.schemas.update(f.schemas)
        res.channels.update(f.channels)
        f.close()
    try:
        fh = open(path, 'rb')
    except OSError as exc:
        raise BagError(f'{path}: cannot open: {exc.strerror}') from None
    with fh:
        head = fh.read(MAGIC_LEN)
        if head != MAGIC:
            raise BagError(f'{path}: not an MCAP file' if head else f'{path}: empty file')
        res.size = size = fh.seek(0, 2)
        buf = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        try:
            _scan(_Scanner(buf, size, res, hints, limit or size), progress)
            if res.summary is None:
                _borrow_from_damaged_summary(buf, size, res)
            if res.data_end is None and not any(g.tail for g in res.gaps) and \
                    res.summary is None:
                # ends on a record boundary but unfinished: what the writer had not written
                # yet is unknown, like the rest of a file cut inside a record
                res.gaps.append(Gap(size, size, 'file ends without a data end record (not '
                                    'finalised)', tail=True))
        finally:
            try:
                buf.close()
            except BufferError:     # a view still alive in a traceback: closed when collected
                pass
    _account_gaps(res)
    return res


def _borrow_from_damaged_summary(buf, size: int, res: Salvage) -> None:
    """Schemas and channels that no intact record gave, from a summary whose CRC fails: the
    summary repeats every one, and each record that still parses to exactly its length is far
    likelier right than not (the damage is somewhere in the summary). Without them the
    messages of every kept chunk after a lost first chunk would have no topic."""
    if size < MAGIC_LEN + FOOTER_LEN or buf[size - MAGIC_LEN:size] != MAGIC or \
            buf[size - FOOTER_LEN] != OP_FOOTER:
        return
    start = FOOTER_BODY.unpack_from(buf, size - FOOTER_LEN + HEAD_LEN)[0]
    pos, end = start, size - FOOTER_LEN
    if not MAGIC_LEN < start <= end:
        return
    while pos + HEAD_LEN <= end:
        op, n = RECORD_HEAD.unpack_from(buf, pos)
        if pos + HEAD_LEN + n > end:
            return
        if op in (OP_SCHEMA, OP_CHANNEL):
            try:
                item = parse_exact(op, memoryview(buf)[pos + HEAD_LEN:pos + HEAD_LEN + n])
            except (ValueError, struct.error, UnicodeDecodeError):
                item = None
            if op == OP_SCHEMA and item is not None and item.id not in res.schemas:
                res.schemas[item.id] = item
            elif op == OP_CHANNEL and item is not None and item.id not in res.channels:
                res.channels[item.id] = item
                res.borrowed.append(item.id)
        pos += HEAD_LEN + n


def _scan(sc: _Scanner, progress) -> None:
    res, buf, limit = sc.res, sc.buf, sc.limit
    pos = MAGIC_LEN
    last: Chunk | None = None          # the chunk whose message indexes may follow
    while pos < limit:
        problem, after = '', None
        if pos + HEAD_LEN > limit:
            problem = f'record header at offset {pos} cut short'
        else:
            op, n = RECORD_HEAD.unpack_from(buf, pos)
            if pos in sc.known and (op, n) != (OP_CHUNK, sc.known[pos] - HEAD_LEN):
                res.repaired.append(f'record header of the chunk at offset {pos} damaged '
                                    f'(read with the length its chunk index gives)')
                op, n = OP_CHUNK, sc.known[pos] - HEAD_LEN
            after = pos + HEAD_LEN + n
            if after > limit:
                problem = f'record 0x{op:02x} at offset {pos} cut short'
                after = None
            else:
                try:
                    if op == OP_CHUNK:
                        last, inner, _ = _chunk(buf, pos, n)
                        for iop, item in inner:
                            (res.schemas if iop == OP_SCHEMA else res.channels)[item.id] = item
                        last.index_end = after
                        res.items.append(last)
                    elif op == OP_MESSAGE_INDEX:
                        cid, entries = parse_message_index(buf, pos, n)
                        _attach_index(last, pos, after, cid, entries)
                    elif op in (OP_SCHEMA, OP_CHANNEL):
                        item = parse_exact(op, memoryview(buf)[pos + HEAD_LEN:after])
                        (res.schemas if op == OP_SCHEMA else res.channels)[item.id] = item
                    elif op == OP_METADATA:
                        name, meta = parse_exact(op, memoryview(buf)[pos + HEAD_LEN:after])
                        res.items.append((pos, HEAD_LEN + n, name, meta))
                    elif op == OP_HEADER:
                        res.profile, p = read_string(buf, pos + HEAD_LEN)
                        res.library, _ = read_string(buf, p)
                    elif op == OP_DATA_END:
                        if n != 4:
                            raise ValueError('data end of the wrong length')
                        res.data_end = pos
                        return
                    elif op == OP_FOOTER:
                        return
                    elif op == OP_MESSAGE:
                        raise ValueError('message outside a chunk')   # vehicle_sim never
                    elif op not in _SKIPPED:
                        raise ValueError(f'unknown opcode 0x{op:02x}')
                    if op != OP_MESSAGE_INDEX and op != OP_CHUNK:
                        last = None
                except (ValueError, struct.error, UnicodeDecodeError, IndexError) as exc:
                    problem = f'record 0x{op:02x} at offset {pos} damaged ({exc})'
        if not problem:
            assert after is not None        # only a record with a problem has no end
            pos = after
            if progress:
                progress(pos)
            continue
        nxt = sc.resync(pos + 1, after)
        gap = Gap(pos, limit if nxt is None else nxt, problem, tail=nxt is None)
        _describe(sc, gap)
        res.gaps.append(gap)
        last = None
        if nxt is None:
            return
        pos = nxt


def _attach_index(last: Chunk | None, pos: int, after: int, cid: int, entries) -> None:
    if last is None or pos != last.index_end:
        return                          # an index of a dropped chunk, or stray: not needed
    last.index_end = after
    last.index_offsets[cid] = pos
    want = last._entries.get(cid)
    if last.index_problem:
        return
    if want is None or len(want) != len(entries) or not np.array_equal(
            np.sort(want.view([('t', '<u8'), ('o', '<u8')]), axis=0),
            np.sort(entries.copy().view([('t', '<u8'), ('o', '<u8')]), axis=0)):
        last.index_problem = (f'message index of channel {cid} after the chunk at offset '
                              f'{last.offset} does not match its messages')


def _describe(sc: _Scanner, gap: Gap) -> None:
    """What a gap held: from the summary's chunk indexes, else from the message indexes after
    a damaged chunk whose length was intact, else nothing known."""
    res, buf = sc.res, sc.buf
    f = res.summary
    if f is not None:
        inside = [c for c in f.chunks if gap.offset <= c.offset < gap.end]
        gap.metadata = [m[2] for m in f.metadata_index if gap.offset <= m[0] < gap.end]
        gap.may_hold_messages = bool(inside or gap.metadata)
        gap.chunks = len(inside)
        if not inside:
            gap.counts = {}                 # a metadata record only
        else:
            gap.start_ns = min(c.start for c in inside)
            gap.end_ns = max(c.end for c in inside)
            counts: dict[int, int] = {}
            known = True                    # every chunk's message indexes readable
            for c in inside:
                try:
                    for cid, idx in _indexes_at(buf, c.index_offsets.values(), sc.limit):
                        counts[cid] = counts.get(cid, 0) + len(idx)
                except ValueError:
                    known = False
                    break
            gap.counts = counts if known else None
        return
    if gap.offset + HEAD_LEN <= sc.size:
        gap.chunks = int(buf[gap.offset] == OP_CHUNK)
    if gap.tail:
        return          # without a summary nothing tells what the rest of the file held
    op, n = RECORD_HEAD.unpack_from(buf, gap.offset)
    if op == OP_MESSAGE_INDEX and gap.offset + HEAD_LEN + n == gap.end:
        gap.may_hold_messages = False       # a malformed index only; the chunk before is kept
        return
    if op != OP_CHUNK or gap.offset + HEAD_LEN + n > gap.end:
        return
    # a chunk record with its framing intact: the message indexes after it (outside the gap,
    # where the scan resumed) may still tell what it held
    p, counts, times = gap.offset + HEAD_LEN + n, {}, []
    try:
        while p + HEAD_LEN <= sc.limit:
            op2, n2 = RECORD_HEAD.unpack_from(buf, p)
            if op2 != OP_MESSAGE_INDEX or p + HEAD_LEN + n2 > sc.limit:
                break
            cid, idx = parse_message_index(buf, p, n2)
            counts[cid] = counts.get(cid, 0) + len(idx)
            if len(idx):
                times += [int(idx[:, 0].min()), int(idx[:, 0].max())]
            p += HEAD_LEN + n2
    except (ValueError, struct.error):
        return
    if counts:
        gap.counts = counts
        gap.start_ns, gap.end_ns = min(times), max(times)


def _indexes_at(buf, offsets, limit: int):
    for off in sorted(offsets):
        op, n = RECORD_HEAD.unpack_from(buf, off)
        if op != OP_MESSAGE_INDEX or off + HEAD_LEN + n > limit:
            raise ValueError('no message index there')
        yield parse_message_index(buf, off, n)


def _account_gaps(res: Salvage) -> None:
    """Bound each gap's unknown time range by the kept chunks around it."""
    chunks = res.chunks
    for g in res.gaps:
        if not g.may_hold_messages or g.start_ns is not None:
            continue
        before = [c.end_ns for c in chunks if c.end <= g.offset and c.messages]
        after = [c.start_ns for c in chunks if c.offset >= g.end and c.messages]
        g.start_ns = max(before) + 1 if before else 0
        g.end_ns = None if g.tail or not after else min(after) - 1


def consistency(res: Salvage) -> str:
    """Why an intact, finalised file's summary or message indexes do not describe its data
    section (empty: they do, the file can be kept as it is)."""
    f = res.summary
    if f is None:
        return res.summary_problem or 'no summary'
    if res.gaps:
        return res.gaps[0].reason
    if res.repaired:
        return res.repaired[0]
    if res.data_end is None or res.data_end + DATA_END_LEN != f.data_end:
        return 'data section does not end where the summary starts'
    chunks = res.chunks
    by_off = {c.offset: c for c in chunks}
    if sorted(by_off) != sorted(c.offset for c in f.chunks):
        return 'summary chunk indexes do not list the chunks of the file'
    for ci in f.chunks:
        c = by_off[ci.offset]
        if c.index_problem:
            return c.index_problem
        if (ci.length, ci.compression, ci.compressed_size, ci.uncompressed_size) != \
                (c.end - c.offset, c.compression, c.csize, c.usize) or \
                (ci.start, ci.end) != (c.start_ns, c.end_ns):
            return f'chunk index of the chunk at offset {c.offset} does not match the chunk'
        if set(c.counts) != set(c.index_offsets) or ci.index_offsets != c.index_offsets or \
                ci.index_length != c.index_end - c.end:
            return f'message indexes of the chunk at offset {c.offset} missing or misplaced'
    st = f.statistics
    counts: dict[int, int] = {}
    for c in chunks:
        for cid, k in c.counts.items():
            counts[cid] = counts.get(cid, 0) + k
    with_msgs = [c for c in chunks if c.messages]
    total = sum(counts.values())
    t0 = min((c.start_ns for c in with_msgs), default=0)
    t1 = max((c.end_ns for c in with_msgs), default=0)
    if (st['message_count'], st['chunk_count'], st['message_start_time'],
            st['message_end_time']) != (total, len(chunks), t0, t1) or \
            {k: v for k, v in st['channel_message_counts'].items() if v} != counts:
        return 'summary statistics do not match the messages'
    meta = [(i[0], i[1], i[2]) for i in res.items if not isinstance(i, Chunk)]
    if sorted(meta) != sorted(f.metadata_index) or st['metadata_count'] != len(meta):
        return 'summary metadata indexes do not match the metadata records'
    return ''

