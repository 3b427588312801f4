"""The e-stop (pure): the latch, a release refused while any publisher may still say
true, and the hold of the first command after a start until the latched publishers
have been heard."""
import pytest

from auv_adaptive_control.estop import ESTOP_RECENT_S, SAMPLE_WAIT_S, EstopLatch, StartupHold


def test_a_true_latches_a_false_never_releases():
    latch = EstopLatch()
    assert latch.message('estop (best effort)', True, 0.0) is True
    assert latch.message('estop (best effort)', True, 0.1) is False     # already latched
    latch.message('estop (best effort)', False, 0.5)
    assert latch.latched and 'estop (best effort)' in latch.reason


def test_a_true_from_any_publisher_within_two_seconds_refuses_the_release():
    """One subscription hears every volatile publisher: another one's false after it
    does not hide a true."""
    latch = EstopLatch()
    latch.message('estop (best effort)', True, 0.0)
    latch.message('estop (best effort)', False, 0.5)          # another button, say
    ok, why = latch.release(1.0)
    assert not ok and 'said true 1.0 s ago' in why and latch.latched
    ok, why = latch.release(ESTOP_RECENT_S + 0.1)
    assert ok and why == 'e-stop released' and not latch.latched


@pytest.mark.parametrize('kept', [[True], [False, True], [True, False, False]])
def test_any_latched_publisher_still_saying_true_refuses_the_release(kept):
    latch = EstopLatch()
    latch.message('estop (transient local)', True, 0.0)
    ok, why = latch.release(100.0, kept)
    assert not ok and 'transient-local e-stop publisher still says true' in why
    assert f'of {len(kept)} kept samples' in why and latch.latched
    assert latch.release(100.0, [False] * len(kept)) == (True, 'e-stop released')


def test_latched_publishers_that_could_not_be_read_refuse_the_release():
    latch = EstopLatch()
    latch.message('estop (transient local)', True, 0.0)
    ok, why = latch.release(100.0, [False], unread='1 of 2 matched')
    assert not ok and '1 of 2 matched' in why and latch.latched


def test_a_release_when_not_latched_succeeds_and_says_so():
    assert EstopLatch().release(0.0) == (True, 'e-stop was not latched')


def test_startup_holds_for_the_listen_window():
    hold = StartupHold(until=1.0, listen=1.0)
    assert 'listening 1 s after the start' in hold.reason(0.5)
    assert hold.reason(1.0) is None and hold.done
    assert hold.reason(0.0) is None                 # once done, done


def test_startup_holds_until_every_latched_publisher_listed_has_matched_and_spoken():
    hold = StartupHold(until=1.0, listen=1.0)
    hold.in_graph = 2
    hold.set_matched(1, 0.9)
    assert 'matched 1 of the 2 latched' in hold.reason(1.5)
    hold.set_matched(2, 1.6)                        # a new match: its sample is awaited
    assert 'last message of a latched' in hold.reason(1.7)
    hold.sample()
    assert hold.reason(1.8) is None


def test_a_matched_publisher_that_sends_nothing_holds_for_a_bounded_time():
    hold = StartupHold(until=1.0, listen=1.0, in_graph=1)
    hold.set_matched(1, 1.2)
    assert hold.reason(1.2 + SAMPLE_WAIT_S - 0.01) is not None
    assert hold.reason(1.2 + SAMPLE_WAIT_S) is None
