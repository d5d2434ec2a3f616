"""The committed reference runs in bags/ still re-simulate exactly with today's physics.

A failure here means the model's results changed: if that is intended, regenerate them with
`bash tools/make_reference_bags.sh` and commit the new bags with the change."""
from __future__ import annotations

import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
BAGS = ('ref_step_steer_80kmh', 'ref_steady_state_circle', 'ref_free_control_release')
EXE = pathlib.Path(sys.executable).parent / 'vehicle_sim_bag'


@pytest.mark.parametrize('name', BAGS)
def test_reference_bag_checks(name):
    bag = ROOT / 'bags' / name
    assert (bag / 'metadata.yaml').exists() and (bag / f'{name}_0.mcap').exists()
    cmd = [str(EXE)] if EXE.exists() else [sys.executable, '-m', 'vehicle_sim.bag_cli']
    r = subprocess.run(cmd + ['check', str(bag)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert 'identical: 26/26 signals' in r.stdout
