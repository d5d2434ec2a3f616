"""One options() for every standard test (simulate.options; drivers re-exports it): each bad
value is a one-line error naming the option, whatever the test; the closed-loop options whose
meaning includes 0 (no integral action, no path margin...) take 0."""
import pytest

from conftest import CONFIG
from vehicle_sim import params as vparams
from vehicle_sim.standard_tests import TESTS, drivers, simulate
from vehicle_sim.standard_tests.simulate import options

DEFAULTS = {'speed': 20.0, 'amplitude': None, 'filter': True, 'band': (0.1, 2.5),
            'filter_order': 6, 'integral_gain': 2.0, 'direction': None}


def test_drivers_and_simulate_share_one_options():
    assert drivers.options is simulate.options


@pytest.mark.parametrize('overrides, message', [
    ({'sped': 1.0}, "t: unknown option 'sped' (options: amplitude, band, "),
    ({'speed': 'fast'}, "t: option 'speed' must be a number, got 'fast'"),
    ({'speed': float('nan')}, "t: option 'speed' must be a number, got nan"),
    ({'speed': True}, "t: option 'speed' must be a number, got True"),
    ({'speed': 0.0}, "t: option 'speed' = 0 must be > 0"),
    ({'amplitude': -0.1}, "t: option 'amplitude' = -0.1 must be > 0"),
    ({'filter': 1}, "t: option 'filter' must be true or false, got 1"),
    ({'band': 3.0}, "t: option 'band' must be a list of numbers, got 3.0"),
    ({'integral_gain': -0.5}, "t: option 'integral_gain' = -0.5 must be >= 0"),
    ({'direction': 'up'}, "t: option 'direction' must be one of left, right, got 'up'"),
])
def test_a_bad_option_is_one_line_naming_it(overrides, message):
    with pytest.raises(simulate.TestOptionError) as e:
        options('t', DEFAULTS, overrides)
    assert str(e.value).startswith(message), str(e.value)
    assert '\n' not in str(e.value)


def test_good_values_keep_their_kind():
    o = options('t', DEFAULTS, {'speed': 30, 'filter_order': 4, 'band': [0.2, 3],
                                'integral_gain': 0, 'direction': 'right',
                                'amplitude': 0.1})
    assert o['speed'] == 30.0 and type(o['speed']) is float
    assert o['filter_order'] == 4 and type(o['filter_order']) is int   # an int stays an int
    assert o['band'] == (0.2, 3.0) and o['integral_gain'] == 0.0
    assert o['direction'] == 'right' and o['amplitude'] == 0.1 and o['filter'] is True


# every test of the catalogue refuses a non-number for a numeric option, naming it
NUMERIC = {name: next(k for k, v in t.defaults.items()
                      if isinstance(v, float) and not isinstance(v, bool))
           for name, t in TESTS.items()}


@pytest.mark.parametrize('name', sorted(TESTS))
def test_every_test_checks_its_options_the_same_way(name):
    car = vparams.load(str(CONFIG / 'default.yaml'))
    key = NUMERIC[name]
    with pytest.raises(ValueError) as e:
        TESTS[name].simulate(car, 'left', **{key: 'x'})
    assert str(e.value) == f"{name}: option '{key}' must be a number, got 'x'"
    with pytest.raises(ValueError) as e:
        TESTS[name].simulate(car, 'left', **{key: -1.0})
    assert f"{name}: option '{key}' = -1 must be " in str(e.value) and '\n' not in str(e.value)


def test_zero_where_zero_means_something():
    """ISO 3888-2 with no path margin runs (the path touches the shrunk lanes); an evaluation
    with the lane change's direction given as a word works."""
    car = vparams.load(str(CONFIG / 'default.yaml'))
    (r,) = TESTS['iso3888-2'].simulate(car, 'left', search_speeds=(60 / 3.6, 60 / 3.6),
                                       path_margin=0.0)
    assert r.kpis['entry_speed'] == pytest.approx(60 / 3.6, rel=1e-3)
    kp = TESTS['iso3888-2'].evaluate(r.series, **r.extra['evaluation'])
    assert kp['passed'] == r.kpis['passed']
