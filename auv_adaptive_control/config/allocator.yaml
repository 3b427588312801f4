# Parameters of allocator_node (defaults). Every one is declared with a descriptor:
#   ros2 param describe /auv/allocator <name>
/**/allocator:
  ros__parameters:
    # thruster layout: a preset (bluerov2-heavy, vectored4) or the path of a layout YAML file [read-only]
    layout: 'bluerov2-heavy'
    # a command stamped this much older than the node's clock, or no command for this long (s), gives zero thrust
    command_timeout: 0.5
    # a command with a force (N) or moment (N m) component beyond this in magnitude is refused as absurd: zero thrust instead
    max_wrench: 100000.0
    # also publish each thruster's force (N) as std_msgs/Float64 on its own topic, as Gazebo's thruster plugin takes it: a pattern with {name}, {index} (0-based) or {number} (1-based), e.g. /model/bluerov2_heavy/joint/thruster{number}_joint/cmd_thrust; empty: none [read-only]
    thruster_topic_pattern: ''
