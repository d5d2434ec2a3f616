"""Recover a bag whose writer died (SIGKILL, power loss): rewrite valid, indexed MCAP files.

Each ``.mcap`` of the bag that is not finalised is read front to back (`bag_reader.scan`); every
intact chunk (and every record outside chunks) is copied into a new file with fresh chunks,
message indexes, statistics, summary and a ``rosbag2`` serialized_metadata record, which then
atomically replaces the damaged file. The open chunk at the moment of the kill (at most
``chunk_duration`` seconds of data, 1 s by default) is what is lost. Finalised files are kept as
they are. Finally ``metadata.yaml`` is written for all files.
"""
from __future__ import annotations

import glob
import os
import struct
from dataclasses import dataclass, field

import yaml

from . import bag_lock
from .bag_reader import BagError, McapFile, ScanResult, _split_index, scan
from .recorder import McapFileWriter, channel_record, schema_record
from .rosbag2_yaml import INT64_MAX, bag_metadata, to_yaml, write_metadata_yaml


@dataclass
class FileReport:
    path: str
    rewritten: bool
    messages: int
    chunks: int
    reason: str = ''
    start: int = INT64_MAX
    end: int = 0


@dataclass
class RecoverReport:
    bag: str
    files: list = field(default_factory=list)
    metadata_written: bool = False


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
        files = sorted(glob.glob(os.path.join(path, '*.mcap')), key=_split_index)
        if not files:
            raise BagError(f'{path}: no .mcap file to recover')
        return files
    if not os.path.exists(path):
        raise BagError(f'{path}: no such file or directory')
    return [path]


def recover(path: str, progress=None, ros_distro: str | None = None) -> RecoverReport:
    """Recover the bag directory (or single .mcap file) at path; see the module docstring."""
    who = bag_lock.holder(path)
    if who is not None:         # replacing files under a live writer loses its data
        raise BagError(bag_lock.refuse_message(path, who, 'not recovering a live bag'))
    report = RecoverReport(path)
    topics = _Topics()
    files_info: list[dict] = []
    distro = ros_distro or os.environ.get('ROS_DISTRO') or 'jazzy'
    for fpath in bag_files(path):
        try:
            f = McapFile(fpath)
            for c in f.chunks:          # a finalised file may still hold a damaged chunk
                try:
                    f.chunk_data(c)
                    f.message_index(c)
                except (ValueError, struct.error):
                    f.close()
                    f = None
                    break
        except BagError:
            f = None
        if f is not None:
            st = f.statistics
            counts = st['channel_message_counts']
            for cid, ch in f.channels.items():
                sch = f.schemas.get(ch.schema_id)
                topics.add(ch.topic, sch.name if sch else '', ch.metadata, counts.get(cid, 0))
            n = st['message_count']
            files_info.append({'path': os.path.basename(fpath),
                               'starting_time': st['message_start_time'] if n else INT64_MAX,
                               'duration': st['message_end_time'] - st['message_start_time']
                               if n else 0, 'message_count': n})
            report.files.append(FileReport(fpath, False, n, len(f.chunks)))
            f.close()
            continue
        rep, info, per_topic = _rewrite(fpath, files_info, topics, distro, progress)
        report.files.append(rep)
    if os.path.isdir(path):
        meta = bag_metadata(topics=topics.list(), files=files_info, ros_distro=distro)
        write_metadata_yaml(path, meta)
        report.metadata_written = True
    bag_lock.remove_stale(path)     # left by the killed recorder; nobody holds it
    return report


def _rewrite(fpath: str, files_info: list, topics: _Topics, distro: str, progress):
    tmp = fpath + '.recover.tmp'
    if os.path.exists(tmp):
        os.unlink(tmp)
    w = McapFileWriter(tmp, fsync=False)
    added: set[int] = set()
    res = ScanResult()

    def on_message(cid, seq, log, pub, data):
        if cid not in added:
            ch = res.channels.get(cid)
            if ch is None:
                return                        # a message without its channel: unusable
            sch = res.schemas.get(ch.schema_id)
            if sch is not None:
                w.add_schema(sch.id, schema_record(sch.id, sch.name, sch.encoding, sch.data))
            w.add_channel(cid, channel_record(cid, ch.schema_id, ch.topic, ch.encoding,
                                              ch.metadata))
            added.add(cid)
        w.add_message(cid, seq, log, pub, data)
        if len(w.buf) >= w.chunk_size:
            w.flush_chunk()

    try:
        scan(fpath, on_message, progress or (lambda done: None), result=res)
    except BagError:
        w.abandon()
        os.unlink(tmp)
        raise
    # channels that never got a message are kept too (rosbag2 registers every topic per file)
    for cid, ch in res.channels.items():
        if cid not in added:
            sch = res.schemas.get(ch.schema_id)
            if sch is not None:
                w.add_schema(sch.id, schema_record(sch.id, sch.name, sch.encoding, sch.data))
            w.add_channel(cid, channel_record(cid, ch.schema_id, ch.topic, ch.encoding,
                                              ch.metadata))
    for name, meta in res.metadata:
        if name != 'rosbag2':
            w.add_metadata(name, meta)
    w.flush_chunk()
    per_topic = {}
    for cid, n in w.channel_counts.items():
        ch = res.channels[cid]
        per_topic[ch.topic] = n
    for cid, ch in res.channels.items():
        sch = res.schemas.get(ch.schema_id)
        topics.add(ch.topic, sch.name if sch else '', ch.metadata, w.channel_counts.get(cid, 0))
    info = {'path': os.path.basename(fpath),
            'starting_time': w.start if w.message_count else INT64_MAX,
            'duration': w.end - w.start if w.message_count else 0,
            'message_count': w.message_count}
    files_info.append(info)
    meta = bag_metadata(topics=topics.list(), files=files_info, ros_distro=distro)
    w.close(to_yaml(meta))
    fd = os.open(tmp, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, fpath)
    parts = []
    if res.damaged:
        parts.append(f'skipped {len(res.damaged)} damaged chunk(s) at offset '
                     f'{", ".join(map(str, res.damaged[:5]))}')
    if not res.complete and res.reason:
        parts.append(f'dropped the rest: {res.reason}')
    reason = '; '.join(parts)
    rep = FileReport(fpath, True, w.message_count, len(w.chunk_indexes), reason,
                     info['starting_time'], info['starting_time'] + info['duration'])
    return rep, info, per_topic
