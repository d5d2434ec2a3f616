"""`vehicle_sim_bag recover` salvages a damaged bag chunk by chunk and says exactly what it lost.

Expectations come from the mcap library, not from vehicle_sim's reader: the chunk offsets are the
summary's ChunkIndex records of the bag before it is damaged, the messages of each chunk are what
mcap's StreamReader / breakup_chunk read at those offsets, and the recovered files are read back
with mcap's make_reader (CRCs validated). Bags are written by the project's Recorder
(helpers_bag.simulated_bag: a consistent vehicle_sim run) and damaged by hand at those offsets.
"""
from __future__ import annotations

import hashlib
import io
import os
import pathlib
import re

import pytest
import yaml
from mcap.reader import breakup_chunk, make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader

from helpers_bag import simulated_bag
from test_recorder import _FillingDisk
from vehicle_sim.bags import recover as bag_recover
from vehicle_sim.bags.cli import main
from vehicle_sim.bags.reader import BagReader
from vehicle_sim.standard_tests import evaluate
from vehicle_sim.standard_tests.evaluate import SourceError

# uncompressed bytes per chunk: a 2 s run at 100 Hz (1010 messages, ~43 kB of records) gives
# two chunks at 24 kB and four at 12 kB; chunk_duration 1e9 s so wall-clock time never closes one
# chunk sizes (bytes) that cut the test bag in two and four; the last-chunk case needs the cut
# at the end of a published step (the five outputs of one step can straddle a chunk boundary,
# and check then counts that step as lost): 24100 puts it there for today's message sizes
TWO_CHUNKS, FOUR_CHUNKS = 24100, 12000


def _sha(path) -> str:
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


def _mcap_chunks(path):
    """[(ChunkIndex, [(topic, log_time, data)])] in file order, read by the mcap library."""
    with open(path, 'rb') as fh:
        summary = make_reader(fh).get_summary()
        topics = {c.id: c.topic for c in summary.channels.values()}
        out = []
        for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            fh.seek(ci.chunk_start_offset)
            raw = fh.read(ci.chunk_length)
            chunk = next(StreamReader(io.BytesIO(raw), skip_magic=True, emit_chunks=True).records)
            out.append((ci, [(topics[m.channel_id], m.log_time, bytes(m.data))
                             for m in breakup_chunk(chunk, validate_crc=True)
                             if isinstance(m, Message)]))
    return out


def _mcap_messages(path):
    """Every message of a finalised file through mcap's indexed reader, CRCs validated."""
    with open(path, 'rb') as fh:
        reader = make_reader(fh, validate_crcs=True)
        return sorted((ch.topic, m.log_time, bytes(m.data))
                      for _, ch, m in reader.iter_messages(log_time_order=False))


def _per_topic(msgs) -> dict:
    out = {}
    for topic, _, _ in msgs:
        out[topic] = out.get(topic, 0) + 1
    return out


def _bag(tmp_path, name, chunk_size, **kw):
    path = tmp_path / name
    simulated_bag(str(path), seconds=2.0, chunk_size=chunk_size, chunk_duration=1e9, fsync=False,
                  **kw)
    return path


def _flip(path, offset):
    data = bytearray(path.read_bytes())
    data[offset] ^= 0xFF
    path.write_bytes(bytes(data))


def _run(capsys, *args):
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def _metadata_matches_mcap(bag):
    """metadata.yaml's per-file, per-topic and total counts against mcap's reading of each file."""
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    total, topics = 0, {}
    assert [f['path'] for f in info['files']] == info['relative_file_paths']
    for f in info['files']:
        msgs = _mcap_messages(bag / f['path'])
        assert f['message_count'] == len(msgs), f['path']
        if msgs:
            times = [t for _, t, _ in msgs]
            assert f['starting_time']['nanoseconds_since_epoch'] == min(times)
            assert f['duration']['nanoseconds'] == max(times) - min(times)
        total += len(msgs)
        for t, n in _per_topic(msgs).items():
            topics[t] = topics.get(t, 0) + n
    assert info['message_count'] == total
    assert {t['topic_metadata']['name']: t['message_count']
            for t in info['topics_with_message_count'] if t['message_count']} == topics
    return info


def test_flipped_byte_in_chunk_1_keeps_all_of_chunk_2_and_reports_chunk_1(tmp_path, capsys):
    bag = _bag(tmp_path, 'two', TWO_CHUNKS)
    f = bag / 'two_0.mcap'
    chunks = _mcap_chunks(f)
    assert len(chunks) == 2                    # the case this test is about
    (c1, lost), (_, kept) = chunks
    _flip(f, c1.chunk_start_offset + c1.chunk_length // 2)      # inside chunk 1's payload
    damaged = _sha(f)
    code, out, err = _run(capsys, 'recover', bag)
    assert code == 0, err
    # every message of chunk 2, exactly, and nothing else
    assert _mcap_messages(f) == sorted(kept)
    # the report: the chunk lost, its time range and its messages per topic
    assert f'chunks: 1 kept, 1 dropped; {len(kept)} messages kept' in out
    span = f't = {c1.message_start_time * 1e-9:.3f} .. {c1.message_end_time * 1e-9:.3f} s'
    lost_line = next(line for line in out.splitlines() if line.strip().startswith('lost t'))
    assert span in lost_line and f': {len(lost)} messages (' in lost_line, out
    per_topic = next(line for line in out.splitlines() if 'per topic, kept / lost' in line)
    for topic in set(_per_topic(kept)) | set(_per_topic(lost)):
        assert f'{topic} {_per_topic(kept).get(topic, 0)} / {_per_topic(lost).get(topic, 0)}' \
            in per_topic, (topic, per_topic)
    # the original bytes are kept next to it, and ignored by the readers
    assert _sha(bag / 'two_0.mcap.orig') == damaged
    _metadata_matches_mcap(bag)
    os.rename(bag / 'metadata.yaml', tmp_path / 'moved.yaml')   # readers glob *.mcap then
    with BagReader(str(bag)) as r:
        assert [os.path.basename(x.path) for x in r.files] == ['two_0.mcap']
        assert r.message_count == len(kept)
    os.rename(tmp_path / 'moved.yaml', bag / 'metadata.yaml')
    assert _run(capsys, 'info', bag)[0] == 0
    # chunk 1 held the start of the run: nothing before the loss to re-simulate, and check says
    # so instead of comparing outputs that depend on the lost inputs
    code, out, err = _run(capsys, 'check', bag)
    assert code == 2 and 'cannot re-simulate' in err and span in err, (out, err)
    # a second recover finds nothing to do and keeps the first one's .orig
    code, out, _ = _run(capsys, 'recover', bag)
    assert code == 0 and 'already complete' in out and 'up to date' in out
    assert sorted(os.listdir(bag)) == ['metadata.yaml', 'metadata.yaml.orig', 'two_0.mcap',
                                       'two_0.mcap.orig']


def test_recover_api_counts_kept_and_lost_per_topic(tmp_path):
    bag = _bag(tmp_path, 'api', FOUR_CHUNKS)
    f = bag / 'api_0.mcap'
    chunks = _mcap_chunks(f)
    assert len(chunks) == 4
    victim = chunks[2][0]
    _flip(f, victim.chunk_start_offset + victim.chunk_length - 100)
    rep = bag_recover.recover(str(bag)).files[0]
    lost = chunks[2][1]
    kept = [m for i, (_, msgs) in enumerate(chunks) if i != 2 for m in msgs]
    assert rep.rewritten and rep.chunks == 3 and rep.chunks_dropped == 1
    assert rep.messages == len(kept) and rep.kept == _per_topic(kept)
    assert rep.lost == _per_topic(lost) and not rep.lost_unknown
    (loss,) = rep.losses
    assert (loss.start_ns, loss.end_ns) == (victim.message_start_time, victim.message_end_time)
    assert loss.counts == _per_topic(lost)
    assert _mcap_messages(f) == sorted(kept)


@pytest.mark.slow
def test_check_of_a_bag_that_lost_a_middle_chunk_is_incomplete_not_a_pass(tmp_path, capsys):
    bag = _bag(tmp_path, 'mid', FOUR_CHUNKS)
    f = bag / 'mid_0.mcap'
    chunks = _mcap_chunks(f)
    victim = chunks[1][0]
    _flip(f, victim.chunk_start_offset + victim.chunk_length // 2)
    assert _run(capsys, 'recover', bag)[0] == 0
    code, out, err = _run(capsys, 'check', bag)
    assert code == 1 and 'identical' not in out, (out, err)
    assert out.splitlines()[-1].startswith('INCOMPLETE: 5/5 signals'), out
    cut = victim.message_start_time
    # the kept outputs logged from the loss on (chunk 0 may end inside the step the lost chunk
    # starts at: the five outputs of one step can straddle a chunk boundary)
    kept = [m for i, (_, msgs) in enumerate(chunks) if i != 1 for m in msgs]
    later = sum(1 for topic, t, _ in kept if topic != '/applied_inputs' and t >= cut)
    assert f'the {later} output samples from t = {cut * 1e-9:.3f} s on were not re-simulated' \
        in out, out
    # the samples compared are the outputs before the lost chunk (mcap's count)
    before = sum(1 for topic, t, _ in kept if topic == '/yaw_rate' and t < cut)
    row = next(line for line in out.splitlines() if line.startswith('/yaw_rate '))
    assert row.split()[:2] == ['/yaw_rate', str(before)] and row.endswith(' ok'), row
    span = f't = {cut * 1e-9:.3f} .. {victim.message_end_time * 1e-9:.3f} s'
    code, out, _ = _run(capsys, 'info', bag)
    assert code == 0 and f'recovered: mid_0.mcap lost the data of {span}' in out, out
    # KPIs of a standard test across the hole would be computed over interpolated samples
    with pytest.raises(SourceError, match='recover lost the data of ' + re.escape(span)):
        evaluate.read(str(bag), ['yaw_rate', 'steering_wheel_angle'])


def test_losing_the_last_chunk_leaves_a_prefix_that_check_verifies(tmp_path, capsys):
    bag = _bag(tmp_path, 'last', TWO_CHUNKS)
    f = bag / 'last_0.mcap'
    (_, first), (c2, _) = _mcap_chunks(f)
    _flip(f, c2.chunk_start_offset + c2.chunk_length // 2)
    assert _run(capsys, 'recover', bag)[0] == 0
    assert _mcap_messages(f) == sorted(first)
    code, out, err = _run(capsys, 'check', bag)
    assert code == 0 and 'identical' in out and 'nothing recorded after it' in out, (out, err)
    series = evaluate.read(str(bag), ['yaw_rate'])       # a prefix evaluates as it is
    assert len(series.t) == sum(1 for topic, _, _ in first if topic == '/yaw_rate')


@pytest.mark.parametrize('where', ['index entry', 'index length', 'summary', 'chunk length'])
def test_damaged_index_or_summary_of_a_finalised_file_is_rebuilt(tmp_path, capsys, where):
    bag = _bag(tmp_path, 'idx', TWO_CHUNKS)
    f = bag / 'idx_0.mcap'
    everything = _mcap_messages(f)
    chunks = _mcap_chunks(f)
    c = chunks[1][0]
    first_index = min(c.message_index_offsets.values())
    size = f.stat().st_size
    offset = {
        # MessageIndex: opcode, length (8), channel (2), entries' length (4), then (log, offset)
        # pairs: a bit of the first entry's offset into the chunk
        'index entry': first_index + 9 + 2 + 4 + 8,
        'index length': first_index + 1,
        # a byte of the summary section (schemas, channels, statistics, indexes) before the
        # footer (37 bytes) and closing magic
        'summary': size - 37 - 8 - 40,
        'chunk length': chunks[0][0].chunk_start_offset + 3,
    }[where]
    _flip(f, offset)
    damaged = _sha(f)
    code, out, err = _run(capsys, 'recover', bag)
    assert code == 0, err
    assert 'rewritten' in out and 'nothing lost' in out and 'already complete' not in out, out
    assert _mcap_messages(f) == everything
    assert _sha(bag / 'idx_0.mcap.orig') == damaged
    _metadata_matches_mcap(bag)
    assert _run(capsys, 'info', bag)[0] == 0
    code, out, err = _run(capsys, 'check', bag)
    assert code == 0 and 'identical' in out, (out, err)


def test_split_bag_metadata_counts_equal_what_mcap_reads(tmp_path, capsys):
    bag = tmp_path / 'split'
    simulated_bag(str(bag), seconds=2.0, chunk_size=4096, chunk_duration=1e9, fsync=False,
                  split_size=16000)
    files = sorted(os.listdir(bag))
    mcaps = [x for x in files if x.endswith('.mcap')]
    assert len(mcaps) >= 2
    f = bag / mcaps[0]
    chunks = _mcap_chunks(f)
    victim = chunks[len(chunks) // 2][0]
    _flip(f, victim.chunk_start_offset + victim.chunk_length // 2)
    untouched = {m: _sha(bag / m) for m in mcaps[1:]}
    assert _run(capsys, 'recover', bag)[0] == 0
    info = _metadata_matches_mcap(bag)
    assert info['relative_file_paths'] == mcaps
    assert {m: _sha(bag / m) for m in mcaps[1:]} == untouched      # intact files kept as is
    assert not any(os.path.exists(bag / (m + '.orig')) for m in mcaps[1:])


class _DiskWithRoom(_FillingDisk):
    """A new file on a disk with `room` free bytes (shared by every file of the run): a write
    past that fails like a full disk."""

    def __init__(self, path, room):
        super().__init__(path, None)
        self._room = room

    def write(self, blob):
        if len(blob) > self._room[0]:
            raise OSError(28, 'No space left on device')
        self._room[0] -= len(blob)
        return self._fh.write(blob)


def test_full_disk_leaves_the_bag_as_it_was_and_no_stray_file(tmp_path, capsys, monkeypatch):
    bag = _bag(tmp_path, 'full', TWO_CHUNKS)
    f = bag / 'full_0.mcap'
    c1 = _mcap_chunks(f)[0][0]
    _flip(f, c1.chunk_start_offset + c1.chunk_length // 2)
    before = {n: _sha(bag / n) for n in os.listdir(bag)}
    # how much the recovered file takes: recover a copy on a disk with room
    import shutil
    shutil.copytree(bag, tmp_path / 'copy')
    assert _run(capsys, 'recover', tmp_path / 'copy')[0] == 0
    new_size = (tmp_path / 'copy' / 'full_0.mcap').stat().st_size
    # no room at all; room for part of the new .mcap; room for it but not for metadata.yaml
    for room in (0, new_size // 2, new_size + 100):
        left = [room]
        monkeypatch.setattr(bag_recover, '_create', lambda p, left=left: _DiskWithRoom(p, left))
        code, out, err = _run(capsys, 'recover', bag)
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1, (room, err)
        assert 'No space left on device' in lines[0] and 'nothing was changed' in lines[0]
        assert {n: _sha(bag / n) for n in os.listdir(bag)} == before, room
