"""QoS profiles of every project topic, defined once for nodes, recorder and tools.

The loop topics are reliable: lockstep simulation advances only when each message has
arrived, so a dropped sample would stall it. Depth 10 absorbs bursts; durability is
volatile (a late joiner has no use for old commands). /clock is published reliable,
which rclpy's best-effort time-source subscription also matches.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LOOP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                  reliability=ReliabilityPolicy.RELIABLE,
                  durability=DurabilityPolicy.VOLATILE)
STATE = LOOP          # odom
COMMAND = LOOP        # cmd_wrench
REFERENCE = LOOP      # reference (MultiDOFJointTrajectory), reference/pose
ESTIMATE = LOOP       # alpha_hat
CLOCK = LOOP          # /clock, published by the plant
# The controller's own odometry subscription keeps only the newest sample: after a stall
# it answers the present state instead of working through a backlog (measured at 500 Hz:
# p99 odom->command latency 5-7 ms instead of 30 ms). Reliable still: lockstep has one
# sample in flight at a time, so nothing it needs is overwritten.
STATE_NEWEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
