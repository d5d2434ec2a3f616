"""The package's share directory: `share/vehicle_sim/` with config/ (the cars' params files).

ROS finds a package's files through the ament index (`share/ament_index/resource_index/packages/
vehicle_sim` under a prefix of AMENT_PREFIX_PATH, then `<prefix>/share/vehicle_sim`). setup.py's
data_files put them there for colcon (`install/vehicle_sim/share/vehicle_sim`) and for pip (the
environment's prefix: `.venv/share/vehicle_sim`). The install this module belongs to is asked
first, so a node runs with the config files of its own install even when another overlay on
AMENT_PREFIX_PATH also has a vehicle_sim; a source checkout (an editable install) uses its
config/ folder.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

from ..errors import VehicleSimError

PACKAGE = 'vehicle_sim'
DEFAULT_PARAMS = 'config/default.yaml'
_PACKAGE_DIR = Path(__file__).resolve().parents[1]          # .../vehicle_sim


def _own_prefix() -> Path | None:
    """The prefix this copy of the package is installed under (`<prefix>/lib/pythonX.Y/
    site-packages/vehicle_sim`), or None for a source checkout."""
    parts = _PACKAGE_DIR.parts
    for i in range(len(parts) - 1, 1, -1):
        if parts[i] in ('site-packages', 'dist-packages') and parts[i - 2] == 'lib':
            return Path(*parts[:i - 2])
    return None


def _ament_index_prefixes() -> list[Path]:
    """The prefixes of AMENT_PREFIX_PATH whose ament index lists vehicle_sim, in its order."""
    out = []
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix and (Path(prefix) / 'share/ament_index/resource_index/packages' /
                       PACKAGE).is_file():
            out.append(Path(prefix))
    return out


def candidates(relative: str) -> list[Path]:
    """Where `relative` (a path inside the share directory) is looked for, in order."""
    out = []
    prefixes = [p for p in (_own_prefix(), Path(sys.prefix)) if p is not None]
    for prefix in prefixes + _ament_index_prefixes():
        path = prefix / 'share' / PACKAGE / relative
        if path not in out:
            out.append(path)
    checkout = _PACKAGE_DIR.parent
    if (checkout / 'package.xml').is_file():
        out.append(checkout / relative)
    return out


def share_file(relative: str) -> Path:
    """The first existing candidate; a VehicleSimError listing where it looked if none is."""
    looked = candidates(relative)
    for path in looked:
        if path.is_file():
            return path
    raise VehicleSimError(f"the package's {relative} is not installed (looked in: "
                          + ', '.join(str(p) for p in looked) + ')')


def default_params_file() -> Path:
    """config/default.yaml of this install: the car the node runs without a --params-file."""
    return share_file(DEFAULT_PARAMS)
