"""QoS profiles of every project topic, defined once for nodes, recorder and tools.

The loop topics are reliable: lockstep simulation advances only when each message has
arrived, so a dropped sample would stall it. Depth 10 absorbs bursts; durability is
volatile (a late joiner has no use for old commands). /clock is published reliable,
which rclpy's best-effort time-source subscription also matches.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .topics import LOOP_RELIABILITY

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

# Subscriptions of the loop may request best effort instead (parameter loop_reliability
# of the controller, plant and recorder): every publisher stays reliable, so it still
# matches any subscriber (a vehicle driver's default QoS is reliable), but a reliable
# writer whose readers are all best effort runs no acknowledgement protocol. Measured at
# 1 kHz (bench/realtime_loop.py --loop-reliability, four alternating pairs): 1.28 -> 1.18
# cores and 89.9 -> 92.6 % on time on average, within the run-to-run spread; with the
# recorder still reliable nothing was gained. The price: no retransmission to these
# subscribers (lockstep recovers a lost sample by the plant's resend, a bag may miss a
# message when the machine is overloaded). In lockstep the acknowledgements are what
# reliable costs most (each wakes a writer thread on the loop's CPU): auv-sim picks best
# effort there (auv_sim_plant.cli.loop_reliability) and fails a run whose bag lost a
# sample (dds_run.incomplete_lockstep_bag).
def subscription(profile: QoSProfile, loop_reliability: str) -> QoSProfile:
    """``profile`` as a subscription requests it under ``loop_reliability``."""
    if loop_reliability not in LOOP_RELIABILITY:
        raise ValueError(f'loop_reliability must be one of {", ".join(LOOP_RELIABILITY)}, '
                         f'got {loop_reliability!r}')
    if loop_reliability == 'reliable':
        return profile
    return QoSProfile(history=profile.history, depth=profile.depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=profile.durability)
