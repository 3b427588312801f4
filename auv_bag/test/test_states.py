"""Supervisor segments from the controller's /diagnostics statuses."""
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.serialization import serialize_message

from auv_bag.reader import TopicMessages
from auv_bag.states import Segment, active_mask, recorded_segments


def _array(t_s: float, state: str, reason: str, name='/auv/controller: adaptive control'):
    msg = DiagnosticArray()
    msg.header.stamp.sec, nanosec = divmod(int(round(t_s * 1e9)), 1_000_000_000)
    msg.header.stamp.nanosec = nanosec
    msg.status = [DiagnosticStatus(name='/auv/allocator: allocation', values=[
                      KeyValue(key='state', value='OK')]),
                  DiagnosticStatus(name=name, values=[KeyValue(key='state', value=state),
                                                      KeyValue(key='reason', value=reason)])]
    return serialize_message(msg)


def _messages(*rows) -> TopicMessages:
    data = [_array(*r) for r in rows] + [b'\x00\x01 not a message']
    n = len(data)
    return TopicMessages('diagnostic_msgs/msg/DiagnosticArray', data,
                         np.arange(n, dtype=np.int64), np.arange(n, dtype=np.int64))


def test_a_run_with_an_estop_gives_its_segments_in_order() -> None:
    found = recorded_segments(_messages(
        (0.0, 'INACTIVE', 'lifecycle inactive'), (1.0, 'WAITING', 'no command yet'),
        (2.0, 'ACTIVE', 'commanding'), (3.0, 'ACTIVE', 'commanding'),
        (5.0, 'ESTOP', 'e-stop latched by a true on estop'), (6.0, 'INACTIVE', 'released'),
        (7.0, 'ACTIVE', 'commanding'), (9.0, 'ACTIVE', 'commanding')))
    assert [(s.state, s.start_ns / 1e9, s.end_ns / 1e9) for s in found] == [
        ('INACTIVE', 0.0, 1.0), ('WAITING', 1.0, 2.0), ('ACTIVE', 2.0, 5.0),
        ('ESTOP', 5.0, 6.0), ('INACTIVE', 6.0, 7.0), ('ACTIVE', 7.0, 9.0)]
    assert found[3].reason == 'e-stop latched by a true on estop'
    assert [s.last_ns / 1e9 for s in found] == [0.0, 1.0, 3.0, 5.0, 6.0, 9.0]
    # in the e-stop (5 s) and the inactive time after it (6 s) no sample is ACTIVE; a
    # sample between a status of another state and the next ACTIVE one (1.5 s, 6.5 s)
    # was answered by the law, so the change came before it, as for one stamped like
    # the status next to an ACTIVE segment (1.0 s, 6.0 s); after the last status
    # (9.5 s) the controller still commands
    stamps = np.array([0.5, 1.0, 1.5, 2.0, 4.9, 5.5, 5.9, 6.0, 6.5, 7.0, 9.0, 9.5]) * 1e9
    assert active_mask(stamps.astype(np.int64), found).tolist() == [
        False, True, True, True, True, False, False, True, True, True, True, True]


def test_the_first_sample_of_a_simulation_is_active_beside_its_waiting_status() -> None:
    """Sim time stands at 0 until the first step: the controller's WAITING status and
    its first command are both stamped 0."""
    found = recorded_segments(_messages((0.0, 'WAITING', 'no command yet'),
                                        (0.0, 'ACTIVE', 'commanding'),
                                        (1.0, 'ACTIVE', 'commanding')))
    stamps = (np.array([0.0, 0.01, 1.5]) * 1e9).astype(np.int64)
    assert active_mask(stamps, found).tolist() == [True, True, True]


def test_samples_before_a_first_status_that_says_active_are_active() -> None:
    """A recorder that heard the controller's first status late (lockstep runs many
    steps per second of wall time): the samples before it were commanded too."""
    found = recorded_segments(_messages((2.0, 'ACTIVE', 'commanding'),
                                        (4.0, 'ESTOP', 'e-stop latched')))
    stamps = (np.array([0.0, 1.0, 3.9, 4.1, 5.0]) * 1e9).astype(np.int64)
    assert active_mask(stamps, found).tolist() == [True, True, True, False, False]


def test_no_controller_status_gives_no_segment() -> None:
    found = recorded_segments(_messages((0.0, 'ACTIVE', 'x', '/auv/other: thing')))
    assert found == []
    assert not active_mask(np.array([0], dtype=np.int64), found).any()


def test_a_segment_as_a_dict_is_in_seconds_from_an_origin() -> None:
    seg = Segment('ACTIVE', 2_000_000_000, 5_000_000_000, 'commanding', 4_000_000_000)
    assert seg.as_dict(1_000_000_000) == {'state': 'ACTIVE', 'start_s': 1.0, 'end_s': 4.0,
                                          'reason': 'commanding'}
