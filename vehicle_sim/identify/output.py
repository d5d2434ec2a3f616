"""The files of an identification: DIR/identified.yaml, DIR/fit.json, DIR/report.html (no ROS).

identified.yaml is the base params file with the fitted car parameters set (in the section
that applies to the node, as nested or dotted keys, where the base had them), so it loads
wherever a params file does (vehicle_sim_node --params-file, every --params); its first lines
say what was fitted and what the data did not identify. Offsets and delays are properties of
the sensors, not of the car: they are in fit.json only.

Everything is computed before anything is written, and each file goes to a temporary name first
and is renamed into place: an error leaves DIR as it was.
"""
from __future__ import annotations

import json
import os
import tempfile
from typing import Mapping

import yaml

from ..params import ParameterError, flat_from_yaml_text, read_params_file, section_applies
from .names import PARAMETER


def identified_yaml(base_path: str, result) -> str:
    """The text of identified.yaml: the base file's document with the fitted values."""
    text = read_params_file(base_path)
    doc = yaml.safe_load(text)
    fitted = {n: v for n, k, v in zip(result.names, result.kinds, result.values)
              if k == PARAMETER}
    section = next((s for s in doc if section_applies(s)), None)
    if section is None:
        raise ParameterError(f'{base_path}: no section that applies to vehicle_sim')
    tree = doc[section]['ros__parameters']
    for name, value in fitted.items():
        _set(tree, name, float(value))
    not_identified = [n for n, k, ok in zip(result.names, result.kinds, result.identified)
                      if k == PARAMETER and not ok]
    head = [f'# identified by vehicle_sim_identify from {", ".join(t.source for t in result.traces)}',
            f'# base: {base_path}; fitted: {", ".join(fitted) or "(no car parameter)"}']
    if not_identified:
        head.append('# NOT identified (the data do not determine them; see fit.json warnings): '
                    + ', '.join(not_identified))
    body = yaml.safe_dump(doc, sort_keys=False, default_flow_style=False)
    out = '\n'.join(head) + '\n' + body
    flat_from_yaml_text(out, source='identified.yaml')      # it must load as it is written
    return out


def _set(tree: dict, name: str, value: float) -> None:
    """Set dotted `name` in a ros__parameters tree: where the tree holds it (a dotted key at
    some level, or nested maps), else as nested maps."""
    if name in tree:
        tree[name] = value
        return
    head, sep, rest = name.partition('.')
    for key in list(tree):
        if isinstance(key, str) and sep and name.startswith(key + '.') and \
                isinstance(tree[key], dict):
            _set(tree[key], name[len(key) + 1:], value)
            return
    if not sep:
        tree[name] = value
        return
    tree.setdefault(head, {})
    _set(tree[head], rest, value)


def write_files(directory: str, files: Mapping[str, str]) -> None:
    """Write {name: text} into `directory` (created if missing), each through a temporary file
    renamed into place."""
    os.makedirs(directory, exist_ok=True)
    temps = []
    try:
        for name, text in files.items():
            fd, tmp = tempfile.mkstemp(prefix='.' + name + '.', dir=directory)
            temps.append((tmp, os.path.join(directory, name)))
            with os.fdopen(fd, 'w', encoding='utf-8') as f:
                f.write(text)
        for tmp, final in temps:
            os.replace(tmp, final)
    finally:
        for tmp, _ in temps:
            if os.path.exists(tmp):
                os.unlink(tmp)


def fit_json(result) -> str:
    return json.dumps(result.as_json(), indent=2, allow_nan=False) + '\n'
