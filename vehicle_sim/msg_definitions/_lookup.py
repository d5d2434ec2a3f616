"""Look up shipped message definitions; fall back to rosbags (if installed) for other types."""
from __future__ import annotations

import functools
import os

_DIR = os.path.dirname(os.path.abspath(__file__))


@functools.lru_cache(maxsize=None)
def definition(type_name: str) -> tuple[str, str]:
    """(schema encoding, full text) for a type such as 'std_msgs/msg/Float64'.

    Types that are neither shipped nor known to rosbags give ('ros2msg', ''), as rosbag2 does
    when it finds no definition (readers then need the type from elsewhere).
    """
    path = os.path.join(_DIR, type_name.replace('/', '__') + '.msg')
    try:
        with open(path, encoding='utf-8') as fh:
            return 'ros2msg', fh.read()
    except OSError:
        pass
    store = _rosbags_store()
    if store is not None:
        try:
            return 'ros2msg', store.generate_msgdef(type_name, ros_version=2)[0]
        except Exception:  # noqa: BLE001 - unknown to rosbags too
            pass
    return 'ros2msg', ''


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """RIHS01 hash of a type, or '' when unknown."""
    from . import HASHES
    if type_name in HASHES:
        return HASHES[type_name]
    store = _rosbags_store()
    if store is not None:
        try:
            return store.hash_rihs01(type_name)
        except Exception:  # noqa: BLE001
            pass
    return ''


def known_types() -> list[str]:
    from . import HASHES
    return sorted(HASHES)


@functools.lru_cache(maxsize=1)
def _rosbags_store():
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        return None
    return get_typestore(Stores.ROS2_JAZZY)
