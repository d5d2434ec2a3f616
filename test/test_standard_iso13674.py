"""ISO 13674-1 weave on the simulated car against what the model's structure implies.

Derived here (angle mode, docs/standard_tests.md): a linear steering (analytic, simple level)
makes every loop an ellipse whose width is proportional to the phase lag, i.e. to the frequency
as it goes to 0, while its slope at 0 g goes to the steady gradient 5.21/5.22,
dMH/day = r m lR / (l iS AS) (written out below, not taken from analysis.py). Column friction
Fc_H acts on the prescribed steering wheel only: it adds exactly Fc_H to the torque at 0 g and
2 Fc_H to the torque hysteresis and leaves the angle loop alone. Rack friction Fc_R (about the
steering axes) reaches the wheel through the torsion bar as Fc_R / (iS AS), and changes the
angle by that over CT: to first order +Fc_R/(iS AS) on the torque at 0 g and
+2 Fc_R/(iS AS CT) on the angle hysteresis (first order: it also distorts the road-wheel motion
and so the amplitude needed, hence the looser tolerances).
"""
from __future__ import annotations

import pytest

from vehicle_sim import params
from vehicle_sim.standard_tests import TESTS

from conftest import CONFIG

BASE = params.load(str(CONFIG / 'analytic.yaml'))
WIDTHS = ('torque_at_0g', 'angle_hysteresis', 'torque_hysteresis', 'torque_deadband',
          'lateral_acceleration_at_0nm')


def _weave(p, **kw):
    (run,) = TESTS['iso13674-weave'].simulate(p, 'left', **kw)
    return run


def _gradient(p):
    s = p.steering
    return ((s.caster_trail + s.pneumatic_trail) * p.vehicle.mass * p.vehicle.cg_to_rear_axle
            / (p.wheelbase * s.ratio * s.assist_ratio))


@pytest.mark.parametrize('level', ['analytic', 'simple'])
def test_linear_steering_widths_vanish_with_frequency_and_gradient_is_the_closed_form(level):
    p = BASE.replace(**{'steering.model': level})
    fast, slow = _weave(p), _weave(p, frequency=0.02)
    assert fast.kpis['lateral_acceleration_amplitude'] == pytest.approx(2.0, rel=1e-6)
    assert fast.run['speed'] == pytest.approx(100 / 3.6)
    for k in WIDTHS:
        assert fast.kpis[k] > 0.0
        # width ~ sin(phase lag) ~ f: a tenth of the frequency, a tenth of the width (+- 1 %
        # of the larger width for the f^3 terms)
        assert slow.kpis[k] == pytest.approx(0.1 * fast.kpis[k], abs=0.01 * fast.kpis[k]), k
    assert slow.kpis['torque_gradient_0g'] == pytest.approx(_gradient(p), rel=1e-3)
    assert fast.kpis['torque_gradient_0g'] == pytest.approx(_gradient(p), rel=0.05)


def test_complex_level_widths_grow_with_friction_as_derived():
    p = BASE.replace(**{'steering.model': 'complex', 'steering.column_friction': 0.0,
                        'steering.rack_friction': 0.0})
    s = p.steering
    none = _weave(p).kpis
    for fc in (0.3, 0.6):
        col = _weave(p.replace(**{'steering.column_friction': fc})).kpis
        assert col['torque_at_0g'] - none['torque_at_0g'] == pytest.approx(fc, rel=1e-4)
        assert col['torque_hysteresis'] - none['torque_hysteresis'] == pytest.approx(2 * fc,
                                                                                   rel=1e-4)
        assert col['angle_hysteresis'] == pytest.approx(none['angle_hysteresis'], rel=1e-9)
    previous = none
    for fr in (5.0, 25.0):
        rack = _weave(p.replace(**{'steering.rack_friction': fr})).kpis
        to_wheel = fr / (s.ratio * s.assist_ratio)
        assert rack['torque_at_0g'] - none['torque_at_0g'] == pytest.approx(to_wheel, rel=0.1)
        assert rack['angle_hysteresis'] - none['angle_hysteresis'] == pytest.approx(
            2 * to_wheel / s.torsion_bar_stiffness, rel=0.2)
        for k in WIDTHS:
            assert rack[k] > previous[k], k
        previous = rack


def test_weave_directions_mirror_and_evaluate_reads_the_same():
    p = BASE.replace(**{'steering.model': 'complex'})
    (left,), (right,) = (TESTS['iso13674-weave'].simulate(p, d) for d in ('left', 'right'))
    for k, v in left.kpis.items():
        assert right.kpis[k] == pytest.approx(v, rel=1e-6, abs=1e-12), k
    again = TESTS['iso13674-weave'].evaluate(left.series)
    assert again == left.kpis


def test_the_kept_bag_evaluates_to_the_run_kpis(tmp_path, capsys):
    """The weave through vehicle_sim_test run (kept bag, 100 Hz outputs) and evaluate: the
    loops are sampled 10x more coarsely than in the run, the KPIs agree to 0.1 %."""
    import json

    from vehicle_sim.standard_tests import cli

    out = tmp_path / 'weave'
    assert cli.main(['run', 'iso13674-weave', '--params', str(CONFIG / 'complex.yaml'), '-o',
                     str(out), '--no-progress', '--direction', 'left']) == 0
    (run,) = json.loads((out / 'kpis.json').read_text())
    capsys.readouterr()
    bag = str(out / 'runs' / '000-complex-iso13674-weave-left')
    assert cli.main(['evaluate', 'iso13674-weave', bag, '--json']) == 0
    (got,) = json.loads(capsys.readouterr().out)
    assert got['run']['speed'] == pytest.approx(100 / 3.6, rel=1e-12)
    for k, v in run['kpis'].items():
        assert got['kpis'][k] == pytest.approx(v, rel=1e-3), k
