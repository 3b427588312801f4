"""What every package of the project shares: a pure numpy core (``auv_common.core``)
and the ROS 2 glue over it (``auv_common.ros``)."""
__version__ = '0.1.0'
