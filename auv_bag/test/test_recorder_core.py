"""The recorder's rules without DDS: topic selection, QoS choice, loss accounting, and the
writer thread's bounded queue."""
from __future__ import annotations

import json
import os
import sys
import threading
from pathlib import Path

os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)   # ament index finds share/<pkg>

import pytest
from rclpy.qos import DurabilityPolicy
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from auv_bag import BagReader, BagWriter
from auv_bag.parameter_snapshot import own_parameters
from auv_bag.recorder_core import (
    RequestedQos,
    TopicLoss,
    TopicSelection,
    WriteFailure,
    loss_summary,
    recording_record,
    recording_status,
    requested_qos,
)
from auv_bag.writer_thread import ThreadedBagWriter
from auv_common.ros import qos, topics


def resolve_in_auv(name: str) -> str:
    return name if name.startswith('/') else f'/auv/{name}'


def test_default_selection_records_the_loop_safety_and_namespace() -> None:
    sel = TopicSelection.build(topics.RECORDED_BY_DEFAULT, resolve_in_auv, '/auv')
    for name in ('/auv/odom', '/auv/cmd_wrench', '/auv/reference/pose', '/auv/estop',
                 '/diagnostics', '/clock', '/tf', '/tf_static', '/parameter_events',
                 '/auv/thrusters/cmd'):
        assert sel.matches(name), name
    for name in ('/rosout', '/other/odom', '/auv/_hidden', '/auv/_private/x'):
        assert not sel.matches(name), name


def test_patterns_and_names() -> None:
    sel = TopicSelection.build(['/sensors/*', 'cmd_?', '_exact'], resolve_in_auv, '/auv')
    assert sel.matches('/sensors/imu/data')          # * crosses '/'
    assert sel.matches('/auv/cmd_x') and not sel.matches('/auv/cmd_xy')
    assert sel.matches('/auv/_exact')                # hidden, but named exactly
    assert not sel.matches('/auv/odom')
    everything = TopicSelection.build(['/*'], resolve_in_auv, '/auv')
    assert everything.matches('/rosout') and everything.matches('/a/b/c')
    root = TopicSelection.build(['*'], resolve_in_auv, '/')
    assert root.matches('/odom') and root.matches('/auv/odom')
    with pytest.raises(ValueError, match='empty'):
        TopicSelection.build(['odom', ' '], resolve_in_auv, '/auv')


@pytest.mark.parametrize('offered, force, wanted', [
    ([], False, RequestedQos(True, False)),                        # nobody yet: reliable
    ([('reliable', 'volatile')], False, RequestedQos(True, False)),
    ([('best_effort', 'volatile')], False, RequestedQos(False, False)),
    ([('reliable', 'transient_local')], False, RequestedQos(True, True)),
    ([('reliable', 'transient_local'), ('reliable', 'volatile')], False,
     RequestedQos(True, False)),
    ([('reliable', 'volatile'), ('best_effort', 'volatile')], False,
     RequestedQos(False, False)),
    ([('reliable', 'volatile')], True, RequestedQos(False, False)),
])
def test_requested_qos_matches_every_publisher(offered, force, wanted) -> None:
    assert requested_qos(offered, force) == wanted


def test_requested_qos_before_any_publisher_is_what_is_expected() -> None:
    expected = RequestedQos(True, True)
    assert requested_qos([], False, expected) == expected
    assert requested_qos([], True, expected) == RequestedQos(False, True)
    assert requested_qos([('reliable', 'volatile')], False, expected) == RequestedQos(True,
                                                                                       False)


def test_sequence_gaps_single_publisher_restart_and_many_publishers() -> None:
    loss = TopicLoss()
    # the first sample is number 5: four were sent before the recorder matched
    assert [loss.observe_sequence(s, True) for s in (5, 6, 9, 10)] == [4, 0, 2, 0]
    assert (loss.lost_before_match, loss.lost_sequence) == (4, 2)
    assert loss.observe_sequence(3, True) == 2           # a restarted publisher, at 3
    assert loss.observe_sequence(5, True) == 1
    assert loss.observe_sequence(9, False) == 0          # two publishers: not attributable
    assert loss.observe_sequence(40, True) == 0          # one left: a baseline, no count
    assert loss.observe_sequence(42, True) == 1
    assert loss.observe_sequence(0, True) == 0           # no sequence numbers at all
    assert (loss.lost_before_match, loss.lost_sequence) == (6, 4)
    assert loss.several_publishers
    loss.lost_dds = 3                                    # part of the same loss, seen by DDS
    loss.lost_queue_full = 4
    loss.lost_write = 5
    assert loss.lost == 6 + 4 + 4 + 5
    loss.lost_dds = 20                                   # DDS saw more than the numbers
    assert loss.lost == 20 + 4 + 5


def test_a_topic_whose_first_sample_is_number_one_lost_nothing() -> None:
    loss = TopicLoss()
    assert [loss.observe_sequence(s, True) for s in (1, 2, 3)] == [0, 0, 0]
    assert loss.lost == 0 and not loss.several_publishers


def test_recording_record_and_summary() -> None:
    ok, lossy = TopicLoss(received=10), TopicLoss(received=7, lost_sequence=3)
    late = TopicLoss(received=2, lost_before_match=2)
    record = recording_record({'/a': ok, '/b': lossy, '/c': late},
                              {'/a': 10, '/b': 7, '/c': 2})
    assert json.loads(record['/b']) == {'received': 7, 'written': 7, 'lost': 3,
                                        'lost_dds': 0, 'lost_sequence': 3,
                                        'lost_before_match': 0, 'lost_queue_full': 0,
                                        'lost_write': 0, 'several_publishers': False}
    assert json.loads(record['/c'])['lost'] == 2
    assert loss_summary({'/a': ok}) == 'nothing lost'
    assert loss_summary({'/a': ok, '/b': lossy, '/c': late}) == (
        'lost /b: 3 (sequence gaps 3), /c: 2 (before the recorder matched 2)')


def test_the_status_is_an_error_with_the_reason_a_warning_on_loss_else_ok() -> None:
    ok, late = TopicLoss(received=3), TopicLoss(received=2, lost_before_match=1)
    assert recording_status({'/a': ok}, None) == ('OK', 'recording, nothing lost')
    assert recording_status({'/a': ok, '/c': late}, None) == (
        'WARN', 'recording, 1 messages lost: lost /c: 1 (before the recorder matched 1)')
    assert recording_status({'/a': ok}, 'the disk is full') == (
        'ERROR', 'cannot write the bag: the disk is full')


def test_a_write_failure_record_gives_the_span_lost() -> None:
    record = WriteFailure('the disk is full', 2_000_000_000, 3_500_000_000).as_record()
    assert record == {'reason': 'the disk is full', 'written_until_ns': '2000000000',
                      'lost_until_ns': '3500000000', 'lost_span_s': '1.500'}


def test_publishers_keep_two_seconds_at_the_highest_rate_subscriptions_stay_shallow() -> None:
    assert qos.history_depth() == 2000 == qos.STATE.depth == qos.COMMAND.depth
    assert qos.history_depth(50.0) == 100
    assert qos.subscription(qos.COMMAND, 'reliable').depth == qos.SUBSCRIPTION_DEPTH
    assert qos.subscription(qos.INPUT_NEWEST, 'best_effort').depth == 1
    assert qos.STATE.durability == DurabilityPolicy.TRANSIENT_LOCAL      # late readers
    assert qos.subscription(qos.STATE, 'reliable').durability == DurabilityPolicy.VOLATILE
    with pytest.raises(ValueError):
        qos.history_depth(0.0)


def test_own_parameters_leave_out_what_every_node_has() -> None:
    values = {'gamma': 1.0, 'use_sim_time': True, 'qos_overrides./odom.depth': 5,
              'start_type_description_service': True}
    assert own_parameters(values) == {'gamma': 1.0}


class _SlowWriter(BagWriter):
    """A BagWriter whose writes wait for ``release``: a disk that has stalled."""

    def __init__(self, bag_dir: Path) -> None:
        super().__init__(bag_dir)
        self.release = threading.Event()

    def write(self, *args, **kwargs) -> None:
        self.release.wait(30)
        super().write(*args, **kwargs)


def test_full_queue_refuses_instead_of_waiting_and_the_rest_is_written(tmp_path: Path
                                                                      ) -> None:
    data = serialize_message(String(data='x' * 1000))
    slow = _SlowWriter(tmp_path / 'bag')
    bag = ThreadedBagWriter(slow, limit_bytes=20 * len(data))
    bag.add_topic('/t', 'std_msgs/msg/String', [], None)
    bag.add_metadata('note', {'k': 'v'})
    accepted = [bag.put('/t', data, 1_000 + i, 1_000 + i) for i in range(100)]
    # the first message may already be in the writer (waiting), so 20 or 21 fit
    assert 20 <= sum(accepted) <= 21 and not accepted[-1]
    assert bag.queued_bytes <= bag.limit_bytes
    slow.release.set()
    bag.close()
    with BagReader(tmp_path / 'bag') as r:
        assert r.topics()['/t'].count == sum(accepted)
        assert r.metadata() == {'note': {'k': 'v'}}
