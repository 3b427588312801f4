"""QoS profiles of every project topic, defined once for nodes, recorder and tools.

The loop topics are reliable: lockstep simulation advances only when each message has
arrived, so a dropped sample would stall it. /clock is published reliable, which rclpy's
best-effort time-source subscription also matches.

Publishers keep ``HISTORY_S`` of samples at ``MAX_RATE_HZ``, the highest loop rate the
project supports: a reliable reader that stalls (a recorder stopped by the scheduler, a
disk hiccup) for up to that long gets every sample resent when it resumes. State and
estimates are offered transient local, so one that matches late (a recorder discovering
the trajectory after the plant has started) gets what was sent before it matched, if it
asks for it. Commands are volatile, as ROS command topics are: nobody is ever handed a
command sent before it matched, and none older than ``COMMAND_LIFESPAN_S`` is resent.
Subscriptions that go through ``subscription`` ask for volatile, with
``SUBSCRIPTION_DEPTH``, so a loop node that joins or falls behind works on recent
samples, not on a backlog.
"""
from __future__ import annotations

import math

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from auv_common.ros import topics
from auv_common.ros.topics import LOOP_RELIABILITY

HISTORY_S = 2.0
MAX_RATE_HZ = 1000.0
SUBSCRIPTION_DEPTH = 10
COMMAND_LIFESPAN_S = 1.0    # a command older than this is never resent to anyone


def history_depth(rate_hz: float = MAX_RATE_HZ, seconds: float = HISTORY_S) -> int:
    """Samples a publisher at ``rate_hz`` keeps to cover ``seconds`` of a stalled reader."""
    if not (rate_hz > 0 and seconds > 0 and math.isfinite(rate_hz * seconds)):
        raise ValueError(f'history_depth needs a positive rate and duration, got '
                         f'{rate_hz} Hz and {seconds} s')
    return max(SUBSCRIPTION_DEPTH, math.ceil(rate_hz * seconds))


LOOP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=history_depth(),
                  reliability=ReliabilityPolicy.RELIABLE,
                  durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATE = LOOP          # odom
# Commands: volatile, so a subscriber that matches late (a driver restarted, `ros2 topic
# echo`) gets only new ones, and one that asks for transient local matches nothing (the
# controller reports the incompatible QoS); the writer drops a sample older than the
# lifespan from its history, so no resend to a stalled reader is older than that. A
# reader's own queue is its own: a driver sets its depth (or a lifespan) to match. The
# recorder records every command because the controller waits for it (require_recorder).
COMMAND = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=history_depth(),
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE,
                     lifespan=Duration(seconds=COMMAND_LIFESPAN_S))   # cmd_wrench, setpoints
REFERENCE = LOOP      # reference (MultiDOFJointTrajectory), reference/pose
ESTIMATE = LOOP       # alpha_hat
CLOCK = LOOP          # /clock, published by the plant
# The controller's inputs match any publisher: best effort (a reliable publisher matches
# a best-effort subscription, not the other way round) and volatile (a transient-local
# publisher matches a volatile subscription). Odometry keeps only the newest sample:
# after a stall the controller answers the present state instead of working through a
# backlog; a lockstep plant resends a state whose command does not come.
INPUT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                   reliability=ReliabilityPolicy.BEST_EFFORT,
                   durability=DurabilityPolicy.VOLATILE)
INPUT_NEWEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                          reliability=ReliabilityPolicy.BEST_EFFORT,
                          durability=DurabilityPolicy.VOLATILE)
# e-stop: two subscriptions, so that every publisher matches one: best effort + volatile
# (any publisher, the default QoS included) and reliable + transient local (a latched
# publisher's last message reaches a controller started after it)
ESTOP_ANY = INPUT_NEWEST
ESTOP_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
# the release check's own subscription: every latched publisher's kept samples, a few each
ESTOP_PROBE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
# views (reference/path): reliable + transient local, so a viewer started later still
# gets the planned path, published once
LATCHED = ESTOP_LATCHED
# a lifecycle node's ~/transition_event: reliable as rcl's, transient local so that a
# watcher that starts later (the trajectory node, a recorder) still gets the last steps
LIFECYCLE_EVENTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                              reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL)

# the recorder's progress (topics.RECORDER_PROGRESS): only the newest report counts, and
# a plant that matches the recorder late is handed it (transient local)
PROGRESS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)

# the QoS each loop topic is published with, by its name relative to the namespace: what
# the recorder asks for and what ``auv-bag play`` offers
TOPIC_QOS: dict[str, QoSProfile] = {
    topics.ODOM: STATE,
    topics.CMD_WRENCH: COMMAND,
    topics.REFERENCE: REFERENCE,
    topics.REFERENCE_POSE: REFERENCE,
    topics.ALPHA_HAT: ESTIMATE,
    topics.CLOCK: CLOCK,
}


# Subscriptions of the loop may request best effort instead (parameter loop_reliability
# of the plant and recorder; the controller's inputs are best effort always): every
# publisher stays reliable, so it still matches any subscriber (a vehicle driver's
# default QoS is reliable), but a reliable writer whose readers are all best effort runs
# no acknowledgement protocol. Measured at 1 kHz (bench/realtime_loop.py --loop-
# reliability, four alternating pairs): 1.28 -> 1.18 cores and 89.9 -> 92.6 % on time on
# average, within the run-to-run spread; with the recorder still reliable nothing was
# gained. The price: no retransmission to these subscribers (lockstep recovers a lost
# sample by the plant's resend). In lockstep the acknowledgements are what reliable costs
# most (each wakes a writer thread on the loop's CPU): auv-sim picks best effort there for
# the plant (auv_bringup.cli.loop_reliability) and keeps the recorder reliable, so a
# sample the loop loses costs a resend and the bag still holds every one.
def subscription(profile: QoSProfile, loop_reliability: str) -> QoSProfile:
    """``profile`` as a loop node's subscription requests it under ``loop_reliability``:
    volatile and shallow (the publishers' long history is for stalled or late readers
    such as the recorder)."""
    if loop_reliability not in LOOP_RELIABILITY:
        raise ValueError(f'loop_reliability must be one of {", ".join(LOOP_RELIABILITY)}, '
                         f'got {loop_reliability!r}')
    reliability = (profile.reliability if loop_reliability == 'reliable'
                   else ReliabilityPolicy.BEST_EFFORT)
    return QoSProfile(history=profile.history, depth=min(profile.depth, SUBSCRIPTION_DEPTH),
                      reliability=reliability, durability=DurabilityPolicy.VOLATILE)
