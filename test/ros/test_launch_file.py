"""launch/vehicle_sim.launch.py checked without ROS 2's launch packages (not on PyPI, so not in
the pip venv CI runs in; test_launch.py runs the real `ros2 launch` where they are installed).

Two ways: the file's syntax tree (its arguments, defaults, executables and parameters against
setup.py's entry points and data files, params.SPECS and the shipped configs), and the file
executed against stand-ins for the few launch classes it uses, which record their arguments: so
generate_launch_description() and the nodes it makes for given argument values are checked as
the real launch would see them.
"""
from __future__ import annotations

import ast
import importlib
import importlib.util
import pathlib
import sys
import types

import pytest

from vehicle_sim import maneuvers, params

ROOT = pathlib.Path(__file__).resolve().parents[2]
LAUNCH_FILE = ROOT / 'launch' / 'vehicle_sim.launch.py'
TREE = ast.parse(LAUNCH_FILE.read_text(), str(LAUNCH_FILE))
EXPECTED = {   # the module docstring's argument list, with its defaults
    'params_file': None, 'namespace': '', 'second_car': 'false', 'second_car_namespace': 'car2',
    'second_car_params_file': '', 'maneuver': '', 'maneuver_args': '', 'foxglove_port': '0'}


def _assigned(name):
    for node in TREE.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == name
                                                for t in node.targets):
            return node.value
    raise AssertionError(f'{LAUNCH_FILE.name}: no top-level {name} = ...')


def _console_scripts():
    """setup.py's console_scripts, read from its syntax tree: {executable: 'module:function'}."""
    tree = ast.parse((ROOT / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == 'entry_points':
            eps = ast.literal_eval(node.value)
            return dict(s.replace(' ', '').split('=') for s in eps['console_scripts'])
    raise AssertionError('setup.py: no entry_points')


def test_arguments_and_their_defaults_are_the_documented_ones():
    args = _assigned('ARGUMENTS')
    assert isinstance(args, ast.Dict)
    names = [ast.literal_eval(k) for k in args.keys]
    assert names == list(EXPECTED)
    doc = ast.get_docstring(TREE)
    for key, value in zip(names, args.values):
        assert isinstance(value, ast.Tuple) and len(value.elts) == 2, key
        assert f'\n  {key} ' in doc, f'{key} is not in the docstring argument list'
        if EXPECTED[key] is not None:
            assert ast.literal_eval(value.elts[0]) == EXPECTED[key], key
    # every argument is declared: DeclareLaunchArgument(name, default_value=default, ...) over
    # ARGUMENTS.items() in generate_launch_description
    (gen,) = [n for n in TREE.body if isinstance(n, ast.FunctionDef)
              and n.name == 'generate_launch_description']
    comps = [n for n in ast.walk(gen) if isinstance(n, ast.ListComp)]
    assert any(isinstance(c.elt, ast.Call) and getattr(c.elt.func, 'id', '') ==
               'DeclareLaunchArgument' and ast.unparse(c.generators[0].iter) == 'ARGUMENTS.items()'
               and {k.arg for k in c.elt.keywords} >= {'default_value', 'description'}
               for c in comps)


def test_executables_and_parameters_exist():
    scripts = _console_scripts()
    nodes = [n for n in ast.walk(TREE) if isinstance(n, ast.Call)
             and getattr(n.func, 'id', '') == 'Node']
    executables = {ast.literal_eval(k.value) for n in nodes for k in n.keywords
                   if k.arg == 'executable'}
    assert executables == {'vehicle_sim_node', 'vehicle_sim_maneuver'}
    assert executables <= set(scripts)
    for exe in executables:                      # the entry point's module and function exist
        module, function = scripts[exe].split(':')
        assert callable(getattr(importlib.import_module(module), function)), scripts[exe]
    # the parameters the launch file sets on the node are real parameters
    keys = {ast.literal_eval(k) for n in ast.walk(TREE) if isinstance(n, ast.Dict)
            for k in n.keys if isinstance(k, ast.Constant) and isinstance(k.value, str)}
    assert {'publish_clock', 'foxglove.port'} <= keys - set(EXPECTED)
    assert {'publish_clock', 'foxglove.port'} <= set(params.SPECS)


def test_the_default_params_file_is_installed_and_loads():
    # DEFAULT_PARAMS = <launch dir>/../config/default.yaml, in the sources and in an install
    # (setup.py installs launch/*.launch.py and config/*.yaml side by side under share/)
    expr = _assigned('DEFAULT_PARAMS')
    assert ast.unparse(expr) == "os.path.join(os.path.dirname(HERE), 'config', 'default.yaml')"
    setup = (ROOT / 'setup.py').read_text()
    assert "('share/' + package_name + '/config', glob('config/*.yaml'))" in setup
    assert "('share/' + package_name + '/launch', glob('launch/*.launch.py'))" in setup
    p = params.load(str(ROOT / 'config' / 'default.yaml'))
    assert p.vehicle.mass == 1700.0


# --------------------------------------------------------------------------------------------
# the file executed against recording stand-ins for launch and launch_ros
# --------------------------------------------------------------------------------------------
class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context[self.name]


@pytest.fixture
def launch_module(monkeypatch):
    names = {'launch': ['LaunchDescription'],
             'launch.actions': ['DeclareLaunchArgument', 'EmitEvent', 'LogInfo', 'OpaqueFunction',
                                'RegisterEventHandler'],
             'launch.event_handlers': ['OnProcessExit'], 'launch.events': ['Shutdown'],
             'launch.substitutions': [], 'launch_ros': [], 'launch_ros.actions': ['Node']}
    for mod, classes in names.items():
        m = types.ModuleType(mod)
        for c in classes:
            setattr(m, c, type(c, (_Recorded,), {}))
        monkeypatch.setitem(sys.modules, mod, m)
    sys.modules['launch.substitutions'].LaunchConfiguration = _LaunchConfiguration
    spec = importlib.util.spec_from_file_location('vehicle_sim_launch', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _context(**values):
    """What LaunchConfiguration(name).perform() returns: the defaults unless given."""
    return {**EXPECTED, 'params_file': str(ROOT / 'config' / 'default.yaml'), **values}


def test_description_declares_every_argument(launch_module):
    desc = launch_module.generate_launch_description()
    declared = desc.args[0]
    names = [d.args[0] for d in declared if type(d).__name__ == 'DeclareLaunchArgument']
    assert names == list(EXPECTED)
    default = {d.args[0]: d.kwargs['default_value'] for d in declared[:-1]}
    assert pathlib.Path(default['params_file']) == ROOT / 'config' / 'default.yaml'
    assert type(declared[-1]).__name__ == 'OpaqueFunction'


def test_one_car_by_default_and_it_owns_the_clock(launch_module):
    ctx = _context(params_file='/cars/a.yaml')
    (car,) = launch_module._nodes(ctx)
    assert car.kwargs['executable'] == 'vehicle_sim_node' and car.kwargs['name'] == 'vehicle_sim'
    assert car.kwargs['namespace'] == ''
    assert car.kwargs['parameters'] == ['/cars/a.yaml', {'publish_clock': True}]


def test_second_car_foxglove_and_maneuver(launch_module):
    ctx = _context(params_file='/cars/a.yaml', namespace='car1', second_car='True',
                   foxglove_port='8765', maneuver='step_steer',
                   maneuver_args="--speed-kmh 80 --amplitude-deg '30'")
    first, second, maneuver, handler = launch_module._nodes(ctx)
    assert first.kwargs['namespace'] == 'car1'
    assert first.kwargs['parameters'] == ['/cars/a.yaml', {'publish_clock': True},
                                          {'foxglove.port': 8765}]
    assert second.kwargs['namespace'] == 'car2'
    assert second.kwargs['parameters'] == ['/cars/a.yaml', {'publish_clock': False}]
    assert maneuver.kwargs['executable'] == 'vehicle_sim_maneuver'
    assert maneuver.kwargs['namespace'] == 'car1'
    assert maneuver.kwargs['arguments'] == ['step_steer', '--speed-kmh', '80', '--amplitude-deg',
                                            '30']
    assert 'step_steer' in maneuvers.MANEUVERS
    assert type(handler).__name__ == 'RegisterEventHandler'
    # its own params file for the second car
    _, second, *_ = launch_module._nodes(_context(second_car='true',
                                                  second_car_params_file='/cars/b.yaml'))
    assert second.kwargs['parameters'][0] == '/cars/b.yaml'


@pytest.mark.parametrize('key, value, words', [
    ('second_car', 'yes', "'second_car' must be true or false, not 'yes'"),
    ('foxglove_port', 'eighty', "'foxglove_port' must be an integer, not 'eighty'")])
def test_bad_arguments_are_one_line_errors_naming_them(launch_module, key, value, words):
    with pytest.raises(ValueError) as err:
        launch_module._nodes(_context(**{key: value}))
    assert words in str(err.value) and '\n' not in str(err.value)
