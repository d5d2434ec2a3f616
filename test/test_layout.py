"""model/layout.py's __all__ is a literal (so that type checkers see what model/ re-exports
with its star import): it must name every upper-case constant of the module and every public
function, so a constant added later cannot be left out of `vehicle_sim.model`."""
import inspect

from vehicle_sim import model
from vehicle_sim.model import layout


def test_all_names_every_constant_and_public_function():
    constants = {n for n in vars(layout) if n.isupper()}
    functions = {n for n, f in vars(layout).items()
                 if inspect.isfunction(f) and f.__module__ == layout.__name__
                 and not n.startswith('_')}
    # the packers the model's users call (a sanity check of the discovery above)
    assert {'pack', 'initial_state', 'inputs', 'effective_steering_stiffness'} <= functions
    assert len(layout.__all__) == len(set(layout.__all__)), 'a name listed twice'
    assert set(layout.__all__) == constants | functions


def test_model_reexports_the_layout():
    for name in layout.__all__:
        assert getattr(model, name) is getattr(layout, name), name
