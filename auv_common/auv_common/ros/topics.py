"""Topic names and message types of the project's graph, shared by every node and tool.

Names are relative so that the default namespace ``auv`` (or any remapping) applies;
``/clock`` is global by ROS convention.
"""
from __future__ import annotations

ODOM = 'odom'
CMD_WRENCH = 'cmd_wrench'
REFERENCE = 'reference'
REFERENCE_POSE = 'reference/pose'
ALPHA_HAT = 'alpha_hat'
THRUSTER_SETPOINTS = 'thrusters/setpoints'       # N per thruster (allocator_node)
THRUSTER_NORMALIZED = 'thrusters/normalized'     # the same in [-1, 1]
CMD_WRENCH_ACHIEVABLE = 'cmd_wrench/achievable'  # what the thrusters give for a command
REFERENCE_PATH = 'reference/path'      # the planned path (latched), for viewers
ODOM_TRAIL = 'odom/trail'              # the vehicle's recent poses, for viewers
CLOCK = '/clock'
ESTOP = 'estop'
DIAGNOSTICS = '/diagnostics'
TF = '/tf'
TF_STATIC = '/tf_static'
PARAMETER_EVENTS = '/parameter_events'
DEFAULT_NAMESPACE = 'auv'
# The recorder's report of how far it has taken the odometry (std_msgs/UInt64: the
# publication sequence number of the newest sample it took), sent at least once every
# RECORDER_PROGRESS_EVERY samples. A lockstep plant with recorder_lag_limit waits on it,
# so a run faster than its recording slows down instead of losing samples from the bag.
RECORDER_PROGRESS = 'recorder/progress'
RECORDER_PROGRESS_EVERY = 25
# the limit the project's lockstep runs with a recorder use (auv-sim, sim_launch.py
# record:=true): well inside the recorder's history_depth (1000), so each of its
# subscriptions still holds every sample it has not taken yet
RECORDER_LAG_LIMIT = 200
# what the loop's subscriptions may request (qos.subscription; parameter loop_reliability)
LOOP_RELIABILITY = ('reliable', 'best_effort')

# topic (relative) -> ROS type name, for the recorder and the bag tools
TYPES: dict[str, str] = {
    ODOM: 'nav_msgs/msg/Odometry',
    CMD_WRENCH: 'geometry_msgs/msg/WrenchStamped',
    REFERENCE: 'trajectory_msgs/msg/MultiDOFJointTrajectory',
    REFERENCE_POSE: 'geometry_msgs/msg/PoseStamped',
    ALPHA_HAT: 'std_msgs/msg/Float64MultiArray',
    CLOCK: 'rosgraph_msgs/msg/Clock',
}

# What the recorder records unless told otherwise: the loop, the safety topics, the
# standard global topics and (the relative glob ``*``) every topic under its namespace.
# The loop topics' types are known, so they are subscribed before any publisher exists.
RECORDED_BY_DEFAULT: tuple[str, ...] = (*TYPES, ESTOP, DIAGNOSTICS, TF, TF_STATIC,
                                        PARAMETER_EVENTS, '*')


# the views, for Foxglove and RViz (not in the project's bags: ``ros2 bag record`` them)
VIEW_TYPES: dict[str, str] = {
    REFERENCE_PATH: 'nav_msgs/msg/Path',
    ODOM_TRAIL: 'nav_msgs/msg/Path',
}


def resolve(topic: str, namespace: str = DEFAULT_NAMESPACE) -> str:
    """Absolute name of a project topic under ``namespace``."""
    if topic.startswith('/'):
        return topic
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    return f'{ns}/{topic}'


def leaf(topic: str) -> str:
    """The project topic a recorded name stands for, whatever its namespace
    ('/auv/reference/pose' -> 'reference/pose'); other names are returned as they are."""
    for name in (REFERENCE_POSE, ODOM, CMD_WRENCH, REFERENCE, ALPHA_HAT):
        if topic == name or topic.endswith('/' + name):
            return name
    return topic
