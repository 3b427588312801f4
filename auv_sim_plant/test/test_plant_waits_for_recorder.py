"""plant_node in lockstep with recorder_lag_limit, driven through its topics: no odometry
sample beyond the limit goes out while the recorder's progress says it is behind, a
report lets the run go on, and with no report for recorder_timeout the plant steps on
without the recorder and says why on /rosout."""
from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Log
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from std_msgs.msg import UInt64

from auv_common.core.timebase import stamp_to_ns
from auv_common.ros import qos, topics
from auv_common.ros.messages import wrench_bytes
from auv_common.testing import NodeUnderTest

pytestmark = pytest.mark.dds        # an rclpy context
LIMIT = 50


class Loop:
    """The plant under test, a controller answering each sample with the command of its
    stamp, and a recorder's progress publisher."""

    def __init__(self, ctx: Any, **params: Any) -> None:
        from auv_sim_plant.plant_node import PlantNode
        values = {'recorder_lag_limit': LIMIT, 'min_odom_subscribers': 1, **params}
        self.under = NodeUnderTest(PlantNode(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in values.items()]), ctx)
        probe = self.under.probe
        self._lock = threading.Lock()
        self.received: list[float] = []     # monotonic receive time of each sample
        self._cmd = probe.create_publisher(WrenchStamped, topics.CMD_WRENCH, qos.COMMAND)
        self.progress = probe.create_publisher(UInt64, topics.RECORDER_PROGRESS, qos.PROGRESS)
        probe.create_subscription(Odometry, topics.ODOM, self._answer,
                                  qos.subscription(qos.STATE, 'reliable'))
        self.log = self.under.capture(Log, '/rosout', QoSProfile(depth=100))

    def _answer(self, msg: Odometry) -> None:
        with self._lock:
            self.received.append(time.monotonic())
        self._cmd.publish(wrench_bytes(stamp_to_ns(msg.header.stamp), np.zeros(4),
                                       'base_link_frd'))

    @property
    def samples(self) -> int:
        with self._lock:
            return len(self.received)

    def errors(self) -> list[str]:
        return [m.msg for m in self.log.messages if m.level == Log.ERROR]


def test_no_sample_beyond_the_limit_while_the_recorder_is_behind(ros_context) -> None:
    loop = Loop(ros_context, recorder_timeout=600.0)
    try:
        loop.under.spin_until(lambda: loop.samples >= LIMIT + 1, 60, 'the first samples')
        loop.under.spin_for(1.0)            # the rule over a time: held at the limit
        assert loop.samples == LIMIT + 1
        loop.progress.publish(UInt64(data=LIMIT))       # the recorder has taken 50
        loop.under.spin_until(lambda: loop.samples >= 2 * LIMIT + 1, 60,
                              'the run going on after the report')
        loop.under.spin_for(1.0)
        assert loop.samples == 2 * LIMIT + 1            # and held again, LIMIT further on
        loop.progress.publish(UInt64(data=2 * LIMIT + 1))   # all taken
        loop.under.spin_until(lambda: loop.samples >= 3 * LIMIT + 2, 60, 'the run again')
        assert loop.errors() == []
    finally:
        loop.under.close()


def test_without_reports_the_plant_steps_on_after_recorder_timeout(ros_context) -> None:
    timeout = 1.0
    loop = Loop(ros_context, recorder_timeout=timeout)
    try:
        loop.under.spin_until(lambda: loop.samples >= 4 * LIMIT, 60,
                              'the run going on without the recorder')
        held = loop.received[LIMIT + 1] - loop.received[LIMIT]
        assert held >= timeout, f'sample {LIMIT + 1} came {held:.3f} s after the one before'
        loop.under.spin_until(lambda: loop.errors(), 30, 'the error on /rosout')
        (error,) = loop.errors()
        assert 'reported no progress' in error and 'stepping on without' in error, error
    finally:
        loop.under.close()


def test_a_lag_limit_the_reports_cannot_keep_is_refused() -> None:
    from auv_sim_plant.config import PLANT_PARAMETERS
    with pytest.raises(ValueError, match='recorder_lag_limit must be 0'):
        PLANT_PARAMETERS.build_from({'recorder_lag_limit': topics.RECORDER_PROGRESS_EVERY})
    assert PLANT_PARAMETERS.build_from({'recorder_lag_limit': LIMIT}).recorder_lag_limit == LIMIT
