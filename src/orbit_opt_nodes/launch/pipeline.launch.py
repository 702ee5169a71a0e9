"""ros2 launch orbit_opt_nodes pipeline.launch.py evaluators:=4 record:=true output_dir:=runs

For users with a full ROS 2 install (launch is not on PyPI; `orbit-opt up` does the same
without it). Every node loads `params_file` (default: the package's config/orbit_opt.yaml, one
block per node); the launch arguments below override its values."""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import (
    DeclareLaunchArgument,
    ExecuteProcess,
    OpaqueFunction,
    SetEnvironmentVariable,
)
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node

PARAMS = LaunchConfiguration("params_file")
NETWORK = LaunchConfiguration("network")
SERVER = LaunchConfiguration("discovery_server")


def _network_is(*modes):
    return IfCondition(PythonExpression(["'", NETWORK, f"' in {modes!r}"]))


def _evaluators(context):
    n = int(LaunchConfiguration("evaluators").perform(context))
    return [Node(package="orbit_opt_nodes", executable="evaluator", name=f"evaluator_{k}",
                 parameters=[PARAMS], output="screen") for k in range(1, n + 1)]


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory("orbit_opt_nodes"), "config",
                                  "orbit_opt.yaml")
    return LaunchDescription([
        DeclareLaunchArgument(
            "params_file", default_value=default_params,
            description="the graph's parameter file, one block per node (default: the "
                        "package's config/orbit_opt.yaml)"),
        DeclareLaunchArgument(
            "network", default_value="local",
            description="local (default): the graph is reachable from this machine only "
                        "(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST); multihost: evaluators on "
                        "other hosts may join (docs/multihost.md); discovery-server: they "
                        "join through a Fast DDS Discovery Server (docs/scale.md)"),
        DeclareLaunchArgument(
            "discovery_server", default_value="",
            description="discovery-server mode: the server, host:port (ROS_DISCOVERY_SERVER); "
                        "empty (default): one is started here on port 11811"),
        DeclareLaunchArgument(
            "peers", default_value="",
            description="multihost without multicast: the other hosts, host;host "
                        "(ROS_STATIC_PEERS)"),
        SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST",
                               condition=_network_is("local")),
        # between hosts: the package's Fast DDS profile for lossy links (docs/multihost.md)
        SetEnvironmentVariable("FASTRTPS_DEFAULT_PROFILES_FILE", os.environ.get(
            "FASTRTPS_DEFAULT_PROFILES_FILE", os.path.join(
                get_package_share_directory("orbit_opt_nodes"), "config",
                "fastdds_lossy_links.xml")), condition=_network_is("multihost", "discovery-server")),
        SetEnvironmentVariable("ROS_DISCOVERY_SERVER", PythonExpression(
            ["'", SERVER, "' or '127.0.0.1:11811'"]), condition=_network_is("discovery-server")),
        ExecuteProcess(cmd=["fastdds", "discovery", "--server-id", "0", "--port", "11811"],
                       output="screen", condition=IfCondition(PythonExpression(
                           ["'", NETWORK, "' == 'discovery-server' and '", SERVER, "' == ''"]))),
        SetEnvironmentVariable("ROS_STATIC_PEERS", LaunchConfiguration("peers"),
                               condition=IfCondition(PythonExpression(
                                   ["'", LaunchConfiguration("peers"), "' != ''"]))),
        DeclareLaunchArgument(
            "evaluators", default_value="2",
            description="number of evaluator nodes (evaluator_1..N) started here; one per core "
                        "is right, more can join from other hosts (default 2)"),
        DeclareLaunchArgument(
            "record", default_value="true",
            description="start the recorder, which writes every run to <output_dir>/<run_id>.mcap "
                        "(true|false, default true)"),
        DeclareLaunchArgument(
            "output_dir", default_value="runs",
            description="directory of the recorder's MCAP run logs, relative to the working "
                        "directory (default runs)"),
        DeclareLaunchArgument(
            "batch_timeout_s", default_value="60.0",
            description="seconds [s] before the DE manager re-sends a batch an evaluator has not "
                        "answered to another evaluator (default 60.0)"),
        Node(package="orbit_opt_nodes", executable="problem_server", parameters=[PARAMS],
             output="screen"),
        Node(package="orbit_opt_nodes", executable="de_manager", output="screen",
             parameters=[PARAMS, {"batch_timeout_s": LaunchConfiguration("batch_timeout_s"),
                          # with a recorder, a run waits (<= 10 s) until it has matched the
                          # manager's streams, so a request right after launch is logged too
                          "wait_for_recorder_s": PythonExpression(
                              ["10.0 if '", LaunchConfiguration("record"), "' == 'true' else 0.0"])}]),
        Node(package="orbit_opt_nodes", executable="refiner", parameters=[PARAMS],
             output="screen"),
        Node(package="orbit_opt_nodes", executable="recorder", output="screen",
             parameters=[PARAMS, {"output_dir": LaunchConfiguration("output_dir")}],
             condition=IfCondition(LaunchConfiguration("record"))),
        OpaqueFunction(function=_evaluators),
    ])
