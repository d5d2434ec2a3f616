"""rosbag2's bag directory: metadata.yaml (BagMetadata version 9), the channel QoS text and the
order of its ``<name>_<i>.mcap`` files.

The YAML is emitted by PyYAML in the layout yaml-cpp (rosbag2) gives, so a vehicle_sim bag's
metadata.yaml is the document rosbag2 would write (the reference bags' come out byte for byte;
test/bags/test_rosbag2_yaml.py).
"""
from __future__ import annotations

import glob
import os
import re
from typing import Iterable, Mapping

import yaml

INT64_MAX = 2 ** 63 - 1


class _Rosbag2Dumper(yaml.SafeDumper):
    """PyYAML laid out the way yaml-cpp (rosbag2) emits block YAML: 2-space maps, sequences
    indented under their key, null as ~, the empty string as "" (the reference bags'
    metadata.yaml comes out byte for byte; any other string is quoted where YAML needs it)."""

    def increase_indent(self, flow=False, indentless=False):
        return super().increase_indent(flow, False)

    def ignore_aliases(self, data):
        return True          # a shared QoS mapping is written out each time, not as &id001


_Rosbag2Dumper.add_representer(type(None), lambda d, _: d.represent_scalar(
    'tag:yaml.org,2002:null', '~'))
_Rosbag2Dumper.add_representer(str, lambda d, s: d.represent_scalar(
    'tag:yaml.org,2002:str', s, style='"' if s == '' else None))
_Rosbag2Dumper.add_representer(tuple, _Rosbag2Dumper.represent_list)


def to_yaml(value) -> str:
    """Block-style YAML the way yaml-cpp (rosbag2) emits it: 2-space maps, '- ' sequences."""
    return yaml.dump(value, Dumper=_Rosbag2Dumper, sort_keys=False, default_flow_style=False,
                     indent=2, width=2 ** 31, allow_unicode=True)


def qos_yaml(profiles: Iterable[Mapping]) -> str:
    """The channel's offered_qos_profiles value (YAML::Dump of the profile list)."""
    profiles = list(profiles)
    return to_yaml(profiles).rstrip('\n') if profiles else '[]'


def bag_metadata(*, topics: list[dict], files: list[dict], ros_distro: str,
                 custom_data: Mapping[str, str] | None = None,
                 compression_format: str = '', compression_mode: str = '') -> dict:
    """The rosbag2 BagMetadata mapping (version 9) from per-topic and per-file figures.

    topics: [{name, type, serialization_format, offered_qos_profiles, type_description_hash,
    message_count}]; files: [{path, starting_time, duration, message_count}] (ns; a file without
    messages has starting_time INT64_MAX, as rosbag2 leaves it).
    """
    with_msgs = [f for f in files if f['message_count']]
    start = min((f['starting_time'] for f in with_msgs), default=INT64_MAX)
    end = max((f['starting_time'] + f['duration'] for f in with_msgs), default=start)
    return {
        'version': 9,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': end - start if with_msgs else 0},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(t['message_count'] for t in topics),
        'topics_with_message_count': [
            {'topic_metadata': {'name': t['name'], 'type': t['type'],
                                'serialization_format': t.get('serialization_format', 'cdr'),
                                'offered_qos_profiles': list(t['offered_qos_profiles']),
                                'type_description_hash': t.get('type_description_hash', '')},
             'message_count': t['message_count']} for t in topics],
        'compression_format': compression_format,
        'compression_mode': compression_mode,
        'relative_file_paths': [f['path'] for f in files],
        'files': [{'path': f['path'],
                   'starting_time': {'nanoseconds_since_epoch': f['starting_time']},
                   'duration': {'nanoseconds': f['duration']},
                   'message_count': f['message_count']} for f in files],
        'custom_data': dict(custom_data) if custom_data else None,
        'ros_distro': ros_distro,
    }


def write_metadata_yaml(bag_dir: str, metadata: dict) -> None:
    """Write <bag_dir>/metadata.yaml atomically."""
    path = os.path.join(bag_dir, 'metadata.yaml')
    tmp = path + '.tmp'
    with open(tmp, 'w', encoding='utf-8') as fh:
        fh.write(to_yaml({'rosbag2_bagfile_information': metadata}))
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _split_index(path: str) -> tuple:
    m = re.search(r'_(\d+)\.mcap$', path)
    return (int(m.group(1)) if m else -1, path)


def mcap_files(bag_dir: str) -> list[str]:
    """The .mcap files of a bag directory in recording order (``<name>_<i>.mcap`` by i; a file
    without an index first), for a bag whose metadata.yaml is missing or not trusted."""
    return sorted(glob.glob(os.path.join(bag_dir, '*.mcap')), key=_split_index)
