"""Launch vehicle_sim for ROS users:

    ros2 launch vehicle_sim vehicle_sim.launch.py                          # the default car
    ros2 launch vehicle_sim vehicle_sim.launch.py params_file:=/path/my_car.yaml namespace:=car1
    ros2 launch vehicle_sim vehicle_sim.launch.py second_car:=true         # + /car2, no /clock
    ros2 launch vehicle_sim vehicle_sim.launch.py maneuver:=step_steer \\
        maneuver_args:='--speed-kmh 80 --amplitude-deg 30'                 # ends with the manoeuvre
    ros2 launch vehicle_sim vehicle_sim.launch.py foxglove_port:=8765      # live view (Foxglove)

Arguments (see `ros2 launch vehicle_sim vehicle_sim.launch.py --show-args`):
  params_file            the car's ROS 2 params file (default: the package's config/default.yaml)
  namespace              namespace of the car's node and topics (default: none, topics /yaw_rate, ...)
  second_car             'true' adds a second simulator (default 'false'); it never publishes /clock
                         (publish_clock false) and the first car always does (publish_clock true,
                         even in a namespace), so one clock drives the graph
  second_car_namespace   its namespace (default 'car2')
  second_car_params_file its params file (default: params_file)
  maneuver               a vehicle_sim_maneuver name (step_steer, ramp_steer, ...) driven against
                         the first car; the launch ends when it is done (default '': none)
  maneuver_args          options of vehicle_sim_maneuver, one string (default '')
  foxglove_port          foxglove.port of the first car: 0 = no live view (default)

Works in a ROS 2 workspace (the executables from lib/vehicle_sim, found through the ament index)
and in a pip venv with launch_ros (the executables on PATH).
"""
import os
import shlex

from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, EmitEvent, LogInfo, OpaqueFunction,
                            RegisterEventHandler)
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

HERE = os.path.dirname(os.path.abspath(__file__))
# <share>/vehicle_sim/launch/../config in an install, launch/../config in the sources
DEFAULT_PARAMS = os.path.join(os.path.dirname(HERE), 'config', 'default.yaml')
ARGUMENTS = {
    'params_file': (DEFAULT_PARAMS, "the car's ROS 2 params file"),
    'namespace': ('', "namespace of the car's node and topics"),
    'second_car': ('false', "'true' adds a second simulator that does not publish /clock"),
    'second_car_namespace': ('car2', 'namespace of the second car'),
    'second_car_params_file': ('', 'params file of the second car (default: params_file)'),
    'maneuver': ('', 'vehicle_sim_maneuver manoeuvre driven against the first car (none if empty)'),
    'maneuver_args': ('', 'options of vehicle_sim_maneuver, one string'),
    'foxglove_port': ('0', 'Foxglove WebSocket port of the first car (0 = off)'),
}


def _package():
    """'vehicle_sim' when the ament index has it (a workspace), else None (executables on PATH)."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_prefix
        try:
            get_package_prefix('vehicle_sim')
            return 'vehicle_sim'
        except (PackageNotFoundError, OSError):   # OSError: AMENT_PREFIX_PATH unset (a venv)
            return None
    except ImportError:
        return None


def _nodes(context):
    value = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    package = _package()
    params_file = value['params_file']
    for name in ('second_car', ):
        if value[name].lower() not in ('true', 'false'):
            raise ValueError(f"launch argument '{name}' must be true or false, not {value[name]!r}")
    try:
        port = int(value['foxglove_port'])
    except ValueError:
        raise ValueError("launch argument 'foxglove_port' must be an integer, "
                         f"not {value['foxglove_port']!r}") from None
    # the first car owns /clock even when namespaced (a namespaced node leaves /clock to another
    # unless told: docs/node.md, 'One clock owner by default')
    first = [params_file, {'publish_clock': True}] + ([{'foxglove.port': port}] if port else [])
    actions = [Node(package=package, executable='vehicle_sim_node', name='vehicle_sim',
                    namespace=value['namespace'], parameters=first, output='screen')]
    if value['second_car'].lower() == 'true':
        actions.append(Node(
            package=package, executable='vehicle_sim_node', name='vehicle_sim',
            namespace=value['second_car_namespace'],
            parameters=[value['second_car_params_file'] or params_file, {'publish_clock': False}],
            output='screen'))
    if value['maneuver']:
        maneuver = Node(package=package, executable='vehicle_sim_maneuver',
                        name='vehicle_sim_maneuver', namespace=value['namespace'],
                        arguments=[value['maneuver'], *shlex.split(value['maneuver_args'])],
                        output='screen')
        actions += [maneuver, RegisterEventHandler(OnProcessExit(
            target_action=maneuver, on_exit=_maneuver_exit))]
    return actions


def _maneuver_exit(event, context):
    if event.returncode == 0:
        return [LogInfo(msg='manoeuvre done'), EmitEvent(event=Shutdown(reason='manoeuvre done'))]
    reason = f'manoeuvre failed (vehicle_sim_maneuver exit code {event.returncode})'
    return [LogInfo(msg=reason), EmitEvent(event=Shutdown(reason=reason))]


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=doc)
         for name, (default, doc) in ARGUMENTS.items()] + [OpaqueFunction(function=_nodes)])
