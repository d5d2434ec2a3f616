"""Message packages the node uses only for some interfaces (Autoware's, ackermann_msgs): every
Autoware or ROS install has them, a pip-only venv does not. Imported when asked for, with a
one-line reason when missing."""
from __future__ import annotations

import importlib
from typing import Any

from ..errors import VehicleSimError

# what to install where a ROS 2 Jazzy install lacks them
APT = {'autoware_control_msgs': 'ros-jazzy-autoware-control-msgs',
       'autoware_vehicle_msgs': 'ros-jazzy-autoware-vehicle-msgs',
       'ackermann_msgs': 'ros-jazzy-ackermann-msgs'}


class MissingMessages(VehicleSimError):
    """An interface asked for needs message packages this Python cannot import (exit 2)."""


def message_classes(type_names, needed_by: str) -> dict[str, Any]:
    """'pkg/msg/Name' -> class for each type; MissingMessages naming every missing package and
    `needed_by`, what needs them."""
    classes: dict[str, Any] = {}
    missing: dict[str, str] = {}    # package -> why it is not importable
    for type_name in type_names:
        pkg, _, cls = type_name.split('/')
        try:
            module = importlib.import_module(f'{pkg}.msg')
            classes[type_name] = getattr(module, cls)
        except (ImportError, AttributeError) as exc:
            missing.setdefault(pkg, f'{type(exc).__name__}: {exc}')
    if missing:
        names = sorted(missing)
        raise MissingMessages(
            f"{needed_by} needs the ROS 2 message package{'s' if len(names) > 1 else ''} "
            f"{', '.join(names)}, not importable here ({missing[names[0]]}): source an Autoware "
            f"or ROS 2 install that has {'them' if len(names) > 1 else 'it'} (apt install "
            + ' '.join(APT.get(p, p) for p in names) + ')')
    return classes
