"""Recover a bag left by a killed writer or damaged on disk: keep every intact chunk, say what is lost.

Each ``.mcap`` of the bag (or the single file given) is scanned by :func:`.salvage.salvage`: every
record's framing, every chunk's decompression and CRC, resynchronising after damage on the next
intact record (so one flipped byte costs one chunk, not the rest of the file). A file with
nothing damaged whose summary and message indexes match its data section is kept as it is.
Any other file is rewritten: its schemas and channels (from the summary when that is intact,
since rosbag2 and vehicle_sim put them in the first chunk only), every metadata record and every
intact chunk in file order (one chunk each), with fresh message indexes, statistics, summary and
``rosbag2`` record. When messages may be lost it also gets a ``vehicle_sim.recovered`` metadata
record: the lost log-time ranges and per-topic counts, which `check` reads to refuse to vouch for
a re-simulation past the first loss. Then ``metadata.yaml`` is written for all files.

Nothing is replaced until everything is written: each new file (and metadata.yaml) goes to
``NAME.recover.tmp`` and is fsync'ed; only then is each original kept as ``NAME.orig`` (a hard
link, so no space is needed; ``NAME.orig.1``, ... when that exists) and the new file renamed into
place. A failure while writing (full disk, ...) removes every temporary file and leaves the bag as
it was, with a one-line error. Readers pick ``*.mcap`` files and metadata.yaml lists only the
recovered ones, so the ``.orig`` files are ignored.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Callable

import yaml

from . import lock
from .file_writer import McapFileWriter
from .mcap import LIBRARY, channel_record, schema_record
from .metadata import INT64_MAX, bag_metadata, mcap_files, to_yaml
from .reader import BagError
from .salvage import Chunk, Salvage, chunk_messages, consistency, salvage

RECOVERED = 'vehicle_sim.recovered'     # metadata record of a rewritten file that lost data


@dataclass
class Loss:
    """Data a rewritten file no longer holds."""
    what: str
    start_ns: int                  # log times from start_ns ...
    end_ns: int | None             # ... to end_ns (None: to the end of the recording)
    counts: dict | None            # topic -> messages lost there (None: unknown)

    def as_json(self) -> dict:
        return {'from_ns': self.start_ns, 'to_ns': self.end_ns, 'messages': self.counts,
                'what': self.what}


@dataclass
class FileReport:
    path: str
    rewritten: bool
    messages: int                  # messages it holds now
    chunks: int                    # chunks it holds now (kept intact)
    reason: str = ''               # why it was rewritten
    start: int = INT64_MAX
    end: int = 0
    chunks_dropped: int = 0
    losses: list = field(default_factory=list)         # [Loss]
    kept: dict = field(default_factory=dict)           # topic -> messages kept
    lost: dict = field(default_factory=dict)           # topic -> messages lost (as far as known)
    lost_unknown: bool = False     # more may be lost than `lost` counts (no summary to tell)
    orig: str = ''                 # where its original bytes are kept


@dataclass
class RecoverReport:
    bag: str
    files: list = field(default_factory=list)
    metadata_written: bool = False     # metadata.yaml describes the files (written or unchanged)
    metadata_changed: bool = False
    metadata_orig: str = ''


def span_text(a: int, b: int | None) -> str:
    """A lost log-time range [a, b] (b None: to the end; a is then 1 ns after what is kept)."""
    if b is not None:
        return f't = {a * 1e-9:.3f} .. {b * 1e-9:.3f} s'
    return f't > {(a - 1) * 1e-9:.3f} s' if a > 0 else 't >= 0 s'


def _counts(counts: dict) -> str:
    return ', '.join(f'{t} {n}' for t, n in sorted(counts.items()))


def _lost(f: FileReport, topic: str) -> str:
    """'3', or '3+' / '?' when more may be lost than the file can tell (no summary)."""
    n = f.lost.get(topic, 0)
    return str(n) if not f.lost_unknown else f'{n}+' if n else '?'


def report_lines(f: FileReport) -> list[str]:
    """What recover did to one file: kept as is, or rewritten with what it kept and lost."""
    name = os.path.basename(f.path)
    if not f.rewritten:
        return [f'{name}: already complete ({f.messages} messages), kept']
    orig = f'; original bytes kept in {os.path.basename(f.orig)}' if f.orig else ''
    out = [f'{name}: rewritten ({f.reason}){orig}']
    span = f', {span_text(f.start, f.end)}' if f.messages else ''
    out.append(f'  chunks: {f.chunks} kept, {f.chunks_dropped} dropped; {f.messages} messages '
               f'kept{span}')
    for x in f.losses:
        n = 'an unknown number of messages' if x.counts is None else \
            f'{sum(x.counts.values())} messages ({_counts(x.counts)})'
        out.append(f'  lost {span_text(x.start_ns, x.end_ns)}: {n}; {x.what}')
    if f.losses:
        topics = sorted(set(f.kept) | set(f.lost))
        out.append('  per topic, kept / lost: ' + ', '.join(
            f'{t} {f.kept.get(t, 0)} / {_lost(f, t)}' for t in topics))
    else:
        out.append('  nothing lost')
    return out


def _qos_list(text: str) -> list:
    if not text:
        return []
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    return value if isinstance(value, list) else []


class _Topics:
    """Per-topic totals across files, for metadata.yaml."""

    def __init__(self):
        self.by_name: dict[str, dict] = {}

    def add(self, topic: str, type_name: str, meta: dict, count: int) -> None:
        t = self.by_name.get(topic)
        if t is None:
            t = self.by_name[topic] = {
                'name': topic, 'type': type_name, 'serialization_format': 'cdr',
                'offered_qos_profiles': _qos_list(meta.get('offered_qos_profiles', '')),
                'type_description_hash': meta.get('topic_type_hash', ''), 'message_count': 0}
        t['message_count'] += count

    def list(self) -> list[dict]:
        return list(self.by_name.values())


def bag_files(path: str) -> list[str]:
    if os.path.isdir(path):
        files = mcap_files(path)
        if not files:
            raise BagError(f'{path}: no .mcap file to recover')
        return files
    if not os.path.exists(path):
        raise BagError(f'{path}: no such file or directory')
    return [path]


def _create(path: str):
    """A new output file (tests replace it to simulate a full disk)."""
    return open(path, 'xb', buffering=0)


def _shifted(progress: Callable[[int], None], base: int) -> Callable[[int], None]:
    """progress of one file of a bag: its offsets after the bytes of the files before it."""
    return lambda p: progress(base + p)


def recover(path: str, progress=None, ros_distro: str | None = None) -> RecoverReport:
    """Recover the bag directory (or single .mcap file) at path; see the module docstring."""
    who = lock.holder(path)
    if who is not None:         # replacing files under a live writer loses its data
        raise BagError(lock.refuse_message(path, who, 'not recovering a live bag'))
    report = RecoverReport(path)
    topics = _Topics()
    files_info: list[dict] = []
    distro = ros_distro or os.environ.get('ROS_DISTRO') or 'jazzy'
    staged: list[tuple[str, str]] = []          # (temporary, final)
    made: list[str] = []                        # every temporary file created
    base = 0
    try:
        for fpath in bag_files(path):
            res = salvage(fpath, _shifted(progress, base) if progress else None)
            base += res.size
            why = consistency(res)
            if not why:
                report.files.append(_keep(fpath, res, topics, files_info))
                continue
            tmp = fpath + '.recover.tmp'
            if os.path.exists(tmp):
                os.unlink(tmp)                  # left by a recover that was itself killed
            made.append(tmp)
            report.files.append(_rewrite(fpath, tmp, res, why, topics, files_info, distro))
            staged.append((tmp, fpath))
        if os.path.isdir(path):
            meta = bag_metadata(topics=topics.list(), files=files_info, ros_distro=distro)
            text = to_yaml({'rosbag2_bagfile_information': meta})
            final = os.path.join(path, 'metadata.yaml')
            report.metadata_written = True
            if _read_text(final) != text:
                tmp = final + '.recover.tmp'
                if os.path.exists(tmp):
                    os.unlink(tmp)
                made.append(tmp)
                _write_synced(tmp, text.encode('utf-8'))
                staged.append((tmp, final))
                report.metadata_changed = True
    except OSError as exc:
        for tmp in made:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        where = getattr(exc, 'filename', None) or (made[-1] if made else path)
        raise BagError(f'{where}: cannot write the recovered bag: '
                       f'{exc.strerror or exc}; nothing was changed') from None
    try:
        origs = _commit(staged)
    except OSError as exc:      # a rename refused: some files may be in place already
        raise BagError(f'{exc.filename or path}: cannot put the recovered files in place: '
                       f'{exc.strerror or exc}; every replaced original is kept as .orig, '
                       'the rest as .recover.tmp') from None
    for f in report.files:
        f.orig = origs.get(f.path, '')
    report.metadata_orig = origs.get(os.path.join(path, 'metadata.yaml'), '')
    lock.remove_stale(path)     # left by the killed recorder; nobody holds it
    return report


def _read_text(path: str) -> str | None:
    try:
        with open(path, encoding='utf-8') as fh:
            return fh.read()
    except (OSError, UnicodeDecodeError):
        return None


def _write_synced(path: str, data: bytes) -> None:
    fh = _create(path)
    try:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    finally:
        fh.close()


def _fsync(path: str) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _commit(staged: list[tuple[str, str]]) -> dict:
    """Keep each original as NAME.orig, then rename the new file in; {final: orig path}."""
    origs = {}
    for tmp, final in staged:
        if os.path.exists(final):
            orig, i = final + '.orig', 0
            while os.path.lexists(orig):         # an earlier recover's original stays
                i += 1
                orig = f'{final}.orig.{i}'
            try:
                os.link(final, orig)             # no data blocks: works on a full disk
            except OSError:
                os.rename(final, orig)           # a file system without hard links
            origs[final] = orig
        os.replace(tmp, final)
    if staged:
        try:
            _fsync(os.path.dirname(os.path.abspath(staged[0][1])))
        except OSError:
            pass
    return origs


def _keep(fpath: str, res: Salvage, topics: _Topics, files_info: list) -> FileReport:
    assert res.summary is not None, 'a file kept as it is is consistent: it has its summary'
    st = res.summary.statistics
    counts = st['channel_message_counts']
    kept: dict[str, int] = {}
    for cid, ch in res.channels.items():
        sch = res.schemas.get(ch.schema_id)
        topics.add(ch.topic, sch.name if sch else '', ch.metadata, counts.get(cid, 0))
        kept[ch.topic] = kept.get(ch.topic, 0) + counts.get(cid, 0)
    n = st['message_count']
    info = {'path': os.path.basename(fpath),
            'starting_time': st['message_start_time'] if n else INT64_MAX,
            'duration': st['message_end_time'] - st['message_start_time'] if n else 0,
            'message_count': n}
    files_info.append(info)
    return FileReport(fpath, False, n, len(res.chunks), start=info['starting_time'],
                      end=info['starting_time'] + info['duration'], kept=kept)


def _rewrite(fpath: str, tmp: str, res: Salvage, why: str, topics: _Topics, files_info: list,
             distro: str) -> FileReport:
    chunks = res.chunks
    w = McapFileWriter(tmp, fsync=False, opener=_create,
                       compression=chunks[0].compression if chunks else 'zstd')
    orphans: dict[int, list] = {}       # channel id -> [count, first, last] (channel lost)
    try:
        for sid in sorted(res.schemas):
            s = res.schemas[sid]
            w.add_schema(sid, schema_record(sid, s.name, s.encoding, s.data))
        for cid in sorted(res.channels):
            c = res.channels[cid]
            w.add_channel(cid, channel_record(cid, c.schema_id, c.topic, c.encoding, c.metadata))
        for item in res.items:
            if isinstance(item, Chunk):
                for cid, seq, log, pub, data in chunk_messages(fpath, item):
                    if cid in res.channels:
                        w.add_message(cid, seq, log, pub, data)
                    else:
                        o = orphans.setdefault(cid, [0, log, log])
                        o[0] += 1
                        o[1], o[2] = min(o[1], log), max(o[2], log)
                w.flush_chunk()
            elif item[2] != 'rosbag2':         # rewritten below for the new file
                w.add_metadata(item[2], item[3])
        rep = _account(fpath, res, why, w, orphans)
        if rep.losses:
            w.add_metadata(RECOVERED, {
                'file': os.path.basename(fpath), 'recovered_by': LIBRARY,
                'chunks_kept': str(rep.chunks), 'chunks_dropped': str(rep.chunks_dropped),
                'lost': json.dumps([x.as_json() for x in rep.losses])})
        for cid, ch in res.channels.items():
            sch = res.schemas.get(ch.schema_id)
            topics.add(ch.topic, sch.name if sch else '', ch.metadata, w.channel_counts.get(cid, 0))
        info: dict[str, Any] = {'path': os.path.basename(fpath),
                                'starting_time': w.start if w.message_count else INT64_MAX,
                                'duration': w.end - w.start if w.message_count else 0,
                                'message_count': w.message_count}
        files_info.append(info)
        w.close(to_yaml(bag_metadata(topics=topics.list(), files=files_info,
                                     ros_distro=distro)))
    except BaseException:
        w.abandon()
        raise
    _fsync(tmp)
    rep.start, rep.end = info['starting_time'], info['starting_time'] + info['duration']
    return rep


def _account(fpath: str, res: Salvage, why: str, w: McapFileWriter, orphans: dict) -> FileReport:
    """What the rewritten file keeps and what is lost, per chunk range and per topic."""
    def topic(cid):
        ch = res.channels.get(cid)
        return ch.topic if ch else f'channel {cid}'

    kept: dict[str, int] = {}
    for cid, n in w.channel_counts.items():
        kept[topic(cid)] = kept.get(topic(cid), 0) + n
    losses: list[Loss] = []
    lost: dict[str, int] = {}
    unknown, dropped = False, 0
    f = res.summary
    for g in res.gaps:
        if not g.may_hold_messages:
            continue
        dropped += g.chunks
        counts: dict[str, int] | None = None
        if g.counts is not None:
            counts = {}
            for cid, n in g.counts.items():
                counts[topic(cid)] = counts.get(topic(cid), 0) + n
        where = (f'the rest of the file from offset {g.offset}' if g.tail else
                 f'offset {g.offset} .. {g.end}')
        if g.metadata:
            where += ' with metadata record(s) ' + ', '.join(repr(m) for m in g.metadata)
        losses.append(Loss(f'{where}: {g.reason}', g.start_ns, g.end_ns, counts))
    for cid, (n, first, last) in sorted(orphans.items()):
        losses.append(Loss(f'{n} messages of channel {cid}, whose channel record is lost',
                           first, last, {topic(cid): n}))
    if f is not None:       # the summary's statistics count what the file held
        total = f.statistics['channel_message_counts']
        for cid in sorted(set(total) | set(w.channel_counts)):
            d = total.get(cid, 0) - w.channel_counts.get(cid, 0)
            if d:
                lost[topic(cid)] = lost.get(topic(cid), 0) + d
    else:
        for x in losses:
            if x.counts is None:
                unknown = True
            else:
                for t, n in x.counts.items():
                    lost[t] = lost.get(t, 0) + n
    parts = []
    n_chunks = sum(1 for g in res.gaps if g.may_hold_messages and not g.tail)
    if n_chunks:
        parts.append(f'skipped {n_chunks} damaged chunk(s) or region(s)')
    tail = next((g for g in res.gaps if g.tail), None)
    if tail is not None:
        parts.append(f'dropped the rest: {tail.reason}')
    if not parts:
        parts.append(why)
    if res.borrowed:
        parts.append('channel(s) ' + ', '.join(res.channels[c].topic for c in res.borrowed) +
                     ' taken from the damaged summary')
    return FileReport(fpath, True, w.message_count, len(res.chunks), '; '.join(parts),
                      chunks_dropped=dropped, losses=losses, kept=kept, lost=lost,
                      lost_unknown=unknown)
