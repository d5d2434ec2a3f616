"""`vehicle_sim_bag check --plot` labels each y axis with its unit, draws the error as
its own trace, and prints no offset tick labels such as '+2.2222e1' (the speed at 80 km/h)."""
from __future__ import annotations

import pytest

from conftest import ROOT
from vehicle_sim.bags import check as bag_check

matplotlib = pytest.importorskip('matplotlib')


@pytest.mark.parametrize('name, unit', [('/yaw_rate', 'rad/s'), ('/car2/yaw_rate', 'rad/s'),
                                        ('/tyres/lateral_force_front', 'N'),
                                        ('/odom twist.twist.linear.x', 'm/s'),
                                        ('/odom pose.pose.position.y', 'm'),
                                        ('/imu linear_acceleration.y', 'm/s^2'),
                                        ('/steering/joint_states effort[1]', 'N m'),
                                        ('/steering/joint_states velocity[0]', 'rad/s')])
def test_signal_units(name, unit):
    assert bag_check.signal_unit(name) == unit


@pytest.mark.slow
def test_plot_axes(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt
    figs = []
    monkeypatch.setattr(plt, 'close', figs.append)
    from vehicle_sim.bags.reader import BagReader
    with BagReader(str(ROOT / 'bags' / 'ref_step_steer_80kmh')) as bag:
        result = bag_check.check(bag)
    bag_check.plot(result, str(tmp_path / 'c.png'))
    assert (tmp_path / 'c.png').stat().st_size > 0
    fig = figs[0]
    fig.canvas.draw()
    by_title = {}
    for ax in fig.axes:
        if ax.get_title():
            by_title[ax.get_title().split()[0]] = ax
    speed = next(ax for ax in fig.axes if 'twist.twist.linear.x' in ax.get_title())
    assert speed.get_ylabel() == '[m/s]'
    assert speed.yaxis.get_major_formatter().get_offset() == ''     # no '+2.2222e1'
    assert by_title['/yaw_rate'].get_ylabel() == '[rad/s]'
    # every data panel has an error axis (twin) labelled with the same unit
    err_labels = [ax.get_ylabel() for ax in fig.axes if ax.get_ylabel().startswith('error')]
    assert len(err_labels) == len([s for s in result.signals if 'stamp' not in s.name])
    assert 'error [m/s]' in err_labels
