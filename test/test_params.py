"""Parameters: the config files load, reproduce Table 5.2, and bad files are rejected with a
one-line message that names the key."""
import os
import sys

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import helpers_model as H  # noqa: E402

from vehicle_sim import model as M  # noqa: E402
from vehicle_sim import params  # noqa: E402
from vehicle_sim.params import ParameterError  # noqa: E402


# --------------------------------------------------------------------------------------------
# The shipped configs
# --------------------------------------------------------------------------------------------
def test_config_directory_has_the_four_files():
    names = {f.name for f in H.CONFIG_FILES}
    assert {'default.yaml', 'power_assist.yaml', 'analytic.yaml', 'complex.yaml'} <= names


@pytest.mark.parametrize('path', H.CONFIG_FILES, ids=lambda f: f.name)
def test_every_config_loads_and_is_the_table_5_2_car(path):
    p = params.load(str(path))
    # Table 5.2 (PHYSICS.md): m, l, lF, lR, Jz, CaF, CaR of the chapter's car, exactly.
    assert p.vehicle.mass == 1700.0
    assert p.wheelbase == pytest.approx(2.8, abs=1e-12)
    assert p.vehicle.cg_to_front_axle == 1.4 and p.vehicle.cg_to_rear_axle == 1.4
    assert p.vehicle.yaw_inertia == 2600.0
    assert p.tyres.cornering_stiffness_front == 220000.0
    assert p.tyres.cornering_stiffness_rear == 220000.0
    assert p.steering.model in ('analytic', 'simple', 'complex')


@pytest.mark.parametrize('name, model, assist', [
    ('analytic.yaml', 'analytic', 1.0), ('default.yaml', 'simple', 1.0),
    ('complex.yaml', 'complex', 1.0), ('power_assist.yaml', 'complex', 2.0)])
def test_config_levels(name, model, assist):
    p = H.load(name)
    assert p.steering.model == model
    assert p.steering.assist_ratio == assist


@pytest.mark.parametrize('name, table_value', [
    ('default.yaml', 119438.0), ('analytic.yaml', 119438.0), ('complex.yaml', 119438.0),
    ('power_assist.yaml', 138715.0)])
def test_table_5_2_effective_front_cornering_stiffness(name, table_value):
    """5.27 and 5.28 from the file's values give Table 5.2's CaF,eff within 0.1 % (the issue's
    tolerance: the table's steering rows were lost, so only the result can be matched)."""
    s, t = H.load(name).steering, H.load(name).tyres
    r = s.caster_trail + s.pneumatic_trail                                            # 5.21
    CS = 1.0 / (1.0 / s.axle_stiffness
                + 1.0 / (s.torsion_bar_stiffness * s.ratio ** 2 * s.assist_ratio))    # 5.27
    CFe = 1.0 / (1.0 / t.cornering_stiffness_front + r / CS)                          # 5.28
    assert abs(CFe / table_value - 1.0) < 1e-3, f'CaF,eff = {CFe:.0f} N/rad'
    # rear: no compliance in the model, so CaR,eff = CaR = 220000 N/rad (Table 5.2)
    assert t.cornering_stiffness_rear == 220000.0


def test_model_steering_stiffness_is_5_27():
    for name in ('default.yaml', 'power_assist.yaml'):
        p = H.load(name)
        assert M.effective_steering_stiffness(p) == pytest.approx(H.Car.of(p).CS, rel=1e-14)


def test_every_physics_parameter_is_documented():
    for spec in params.SCHEMA:
        assert spec.doc.strip(), spec.name
        assert spec.unit.strip(), spec.name
        if spec.name.split('.')[0] in params.MODEL_GROUPS:
            assert spec.equation.strip(), f'{spec.name}: no equation/role given'


def test_defaults_are_valid_when_required_values_are_given():
    required = {s.name for s in params.SCHEMA if s.default is None}
    flat = H.load('default.yaml').to_flat()
    p = params.from_flat({k: flat[k] for k in required})
    assert p.steering.model == 'analytic'


# --------------------------------------------------------------------------------------------
# File format: sections, nesting, dotted keys
# --------------------------------------------------------------------------------------------
def _body(path='default.yaml'):
    with open(H.CONFIG_DIR / path, encoding='utf-8') as fh:
        return yaml.safe_load(fh)['/**']['ros__parameters']   # the shipped configs' section


def _write(tmp_path, text, name='p.yaml'):
    f = tmp_path / name
    if isinstance(text, bytes):
        f.write_bytes(text)
    else:
        f.write_text(text, encoding='utf-8')
    return str(f)


def _dump(body, section='vehicle_sim'):
    return yaml.safe_dump({section: {'ros__parameters': body}}, sort_keys=False)


def test_wildcard_section_is_accepted(tmp_path):
    ref = H.load('default.yaml')
    p = params.load(_write(tmp_path, _dump(_body(), section='/**')))
    assert p == ref


def test_leading_slash_and_namespaced_node_sections(tmp_path):
    ref = H.load('default.yaml')
    assert params.load(_write(tmp_path, _dump(_body(), section='/vehicle_sim'))) == ref
    assert params.load(_write(tmp_path, _dump(_body(), section='/cars/vehicle_sim'))) == ref


def test_other_nodes_sections_are_ignored(tmp_path):
    text = _dump(_body()) + yaml.safe_dump({'other_node': {'ros__parameters': {'x': 1}}})
    assert params.load(_write(tmp_path, text)) == H.load('default.yaml')


def test_dotted_and_nested_keys_are_equivalent(tmp_path):
    ref = H.load('default.yaml')
    flat = {k: v for k, v in ref.to_flat().items()}
    # all dotted
    p1 = params.load(_write(tmp_path, _dump(flat), 'dotted.yaml'))
    assert p1 == ref
    # a mix: nested groups with dotted keys inside ros__parameters
    body = _body()
    steering = body.pop('steering')
    for k, v in steering.items():
        body['steering.' + k] = v
    p2 = params.load(_write(tmp_path, _dump(body), 'mixed.yaml'))
    assert p2 == ref


def test_the_same_key_nested_and_dotted_is_rejected(tmp_path):
    body = _body()
    body['vehicle.mass'] = 1500.0
    with pytest.raises(ParameterError, match=r'vehicle\.mass'):
        params.load(_write(tmp_path, _dump(body)))


def test_later_files_override_earlier(tmp_path):
    over = _write(tmp_path, _dump({'vehicle': {'mass': 1500.0}}), 'over.yaml')
    p = params.load(str(H.CONFIG_DIR / 'default.yaml'), over)
    assert p.vehicle.mass == 1500.0
    assert p.vehicle.yaw_inertia == 2600.0


def test_use_sim_time_is_tolerated(tmp_path):
    body = _body()
    body['use_sim_time'] = True
    assert params.load(_write(tmp_path, _dump(body))) == H.load('default.yaml')


# --------------------------------------------------------------------------------------------
# Bad files: one-line ParameterError naming the key (and value and range where one applies)
# --------------------------------------------------------------------------------------------
def _reject(tmp_path, text):
    path = _write(tmp_path, text)
    with pytest.raises(ParameterError) as info:
        params.load(path)
    msg = str(info.value)
    assert '\n' not in msg, f'message is not one line: {msg!r}'
    assert isinstance(info.value, ValueError)
    return msg


def _with(group_key, value):
    body = _body()
    g, k = group_key.split('.')
    body[g][k] = value
    return _dump(body)


@pytest.mark.parametrize('key, value', [
    ('vehicle.mass', -1700.0), ('vehicle.mass', 0.0), ('vehicle.mass', 0),
    ('vehicle.yaw_inertia', 0.0), ('vehicle.yaw_inertia', -2600.0),
    ('tyres.cornering_stiffness_front', 0.0), ('tyres.cornering_stiffness_front', -220000.0),
    ('tyres.cornering_stiffness_rear', 0.0), ('tyres.cornering_stiffness_rear', -1.0),
    ('steering.torsion_bar_stiffness', 0.0), ('steering.torsion_bar_stiffness', -75.5),
    ('steering.axle_stiffness', 0.0), ('steering.axle_stiffness', -30000.0),
    ('steering.ratio', 0.0), ('vehicle.cg_to_front_axle', -1.4),
])
def test_non_positive_mass_inertia_stiffness_rejected(tmp_path, key, value):
    msg = _reject(tmp_path, _with(key, value))
    assert key in msg
    assert f'{float(value):g}' in msg, f'value not named: {msg}'
    assert 'range' in msg.lower(), f'allowed range not named: {msg}'


@pytest.mark.parametrize('key, value', [
    ('vehicle.mass', 'heavy'), ('vehicle.mass', '1700'), ('vehicle.mass', True),
    ('vehicle.mass', None), ('vehicle.mass', [1700.0]), ('vehicle.mass', float('nan')),
    ('vehicle.mass', float('inf')), ('steering.model', 3), ('steering.model', 'fancy'),
    ('steering.boost_torque', 5.0), ('steering.boost_torque', ['a', 'b']),
])
def test_wrong_types_rejected(tmp_path, key, value):
    msg = _reject(tmp_path, _with(key, value))
    assert key in msg


@pytest.mark.parametrize('typo, intended', [
    ('vehicle.mas', None), ('vehicle.yaw_intertia', None), ('tyres.mass', 'vehicle.mass'),
    ('steering.ratioo', None), ('steerin.ratio', None)])
def test_unknown_keys_rejected(tmp_path, typo, intended):
    body = _body()
    body[typo] = 1.0
    msg = _reject(tmp_path, _dump(body))
    assert typo in msg
    if intended:
        assert intended in msg          # the hint names the real parameter


def test_unknown_node_parameter_rejected(tmp_path):
    body = _body()
    body['publish_rate'] = 50.0         # typo of publish_rate_hz
    assert 'publish_rate' in _reject(tmp_path, _dump(body))


def test_nested_mapping_under_a_leaf_is_rejected(tmp_path):
    msg = _reject(tmp_path, _with('vehicle.mass', {'value': 1700.0}))
    assert 'vehicle.mass' in msg


@pytest.mark.parametrize('key', ['vehicle.mass', 'vehicle.yaw_inertia',
                                 'tyres.cornering_stiffness_front', 'steering.ratio',
                                 'steering.axle_stiffness', 'steering.caster_trail'])
def test_missing_required_value_rejected(tmp_path, key):
    body = _body()
    g, k = key.split('.')
    del body[g][k]
    msg = _reject(tmp_path, _dump(body))
    assert key in msg and 'missing' in msg


@pytest.mark.parametrize('text', [
    'vehicle_sim:\n  ros__parameters:\n    vehicle: {mass: 1700.0\n',
    'vehicle_sim:\n  ros__parameters:\n    vehicle:\n      mass: 1700.0\n     yaw_inertia: 2\n',
    'vehicle_sim:\n\tros__parameters: {}\n',
    '"unterminated\n',
])
def test_broken_yaml_rejected(tmp_path, text):
    msg = _reject(tmp_path, text)
    assert 'yaml' in msg.lower()


@pytest.mark.parametrize('text', [
    '', '- 1\n- 2\n', 'just a string\n', 'vehicle_sim: 5\n', 'vehicle_sim:\n  ros__parameters: 3\n',
    'vehicle_sim:\n  parameters: {}\n', 'other_node:\n  ros__parameters: {}\n',
])
def test_wrong_structure_rejected(tmp_path, text):
    _reject(tmp_path, text)


def test_missing_file_rejected_naming_the_path(tmp_path):
    path = str(tmp_path / 'nope.yaml')
    with pytest.raises(ParameterError, match='nope.yaml'):
        params.load(path)


def test_non_utf8_file_rejected(tmp_path):
    """A file with bytes that are not UTF-8 (e.g. saved as Latin-1) is a bad file, not a bare
    UnicodeDecodeError traceback."""
    text = _dump(_body()).encode('utf-8') + b'# Gr\xfc\xdfe\n'
    _reject(tmp_path, text)


@pytest.mark.parametrize('key, value', [
    ('steering.boost_torque', [0.0, 2.0, 1.0]),                      # not ascending
    ('steering.boost_assist', [0.0, 1.0]),                           # no matching boost_torque
    ('tyres.relaxation_length', 0.01),                               # between off and 0.05 m
])
def test_inconsistent_values_rejected_naming_the_key(tmp_path, key, value):
    msg = _reject(tmp_path, _with(key, value))
    assert key.split('.')[1] in msg


# Any YAML value under any key (known or not): load() either succeeds or raises ParameterError,
# never another exception ("a bad file never surfaces as a bare traceback").
_yaml_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=True)
    | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner,
                                                                 max_size=3),
    max_leaves=6)


@pytest.mark.slow
@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from([s.name for s in params.SCHEMA] + ['vehicle', 'x.y', 'steering.z']),
       value=_yaml_values)
def test_any_value_gives_a_parameter_error_or_loads(tmp_path, key, value):
    body = _body()
    if '.' in key and key.split('.')[0] in body and isinstance(body[key.split('.')[0]], dict):
        g, k = key.split('.', 1)
        body[g][k] = value
    else:
        body[key] = value
    path = _write(tmp_path, _dump(body))
    try:
        params.load(path)
    except ParameterError as exc:
        assert '\n' not in str(exc)


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=200))
def test_arbitrary_bytes_give_a_parameter_error(tmp_path, data):
    path = _write(tmp_path, data)
    try:
        params.load(path)
    except ParameterError as exc:
        assert '\n' not in str(exc)
