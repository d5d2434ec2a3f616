"""vehicle_sim.testing: closed-loop tests of your controllers against vehicle_sim (docs/testing.md).

The pytest plugin (entry point `pytest11: vehicle_sim`, module vehicle_sim.testing.plugin) gives
the factory fixtures `vehicle_sim_node` (a subprocess simulator) and `vehicle_sim_inprocess`;
the helpers below work without pytest too.
"""
from .helpers import read_bag, step_response_kpis, steady_value, wait_for_sim_time, \
    wait_for_steady_state
from .sim import (InProcessSimulator, PeriodController, RosContext, SimulatorProcess,
                  bag_messages, private_domain, ros_env, wait_for)

__all__ = ['InProcessSimulator', 'PeriodController', 'RosContext', 'SimulatorProcess',
           'bag_messages', 'private_domain', 'read_bag', 'ros_env', 'steady_value',
           'step_response_kpis', 'wait_for', 'wait_for_sim_time', 'wait_for_steady_state']
