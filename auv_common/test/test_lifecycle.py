"""The lifecycle state machine (pure): rcl_lifecycle's graph and labels, every request
answered, the callbacks' results, and the steps a node publishes."""
import pytest

from auv_common.core import lifecycle as lc


def machine(**results):
    """A machine whose callbacks return ``results[name]`` (default success) and record
    the state each started from."""
    calls = []

    def callback(name):
        def run(start):
            calls.append((name, start))
            result = results.get(name, lc.SUCCESS)
            if isinstance(result, Exception):
                raise result
            return result
        return run
    steps = []
    m = lc.LifecycleMachine({name: callback(name) for name in lc.CALLBACKS.values()},
                            steps.append)
    return m, calls, steps


def test_configure_activate_deactivate_cleanup_shutdown_with_their_steps():
    m, calls, steps = machine()
    assert m.label == 'unconfigured'
    for transition, state in ((lc.CONFIGURE, 'inactive'), (lc.ACTIVATE, 'active'),
                              (lc.DEACTIVATE, 'inactive'), (lc.CLEANUP, 'unconfigured'),
                              (lc.UNCONFIGURED_SHUTDOWN, 'finalized')):
        ok, message = m.request(transition)
        assert ok and m.label == state, message
    assert [c[0] for c in calls] == ['configure', 'activate', 'deactivate', 'cleanup',
                                     'shutdown']
    assert [(s.start_label, s.goal_label) for s in steps[:2]] == [
        ('unconfigured', 'configuring'), ('configuring', 'inactive')]
    assert [s.id for s in steps] == [1, 10, 3, 30, 4, 40, 2, 20, 5, 50]
    assert m.available() == []                  # finalized: nothing more


@pytest.mark.parametrize('path, transition', [
    ((lc.CONFIGURE, lc.ACTIVATE), lc.ACTIVATE),        # activate while active
    ((lc.CONFIGURE, lc.ACTIVATE), lc.CONFIGURE),       # configure while active
    ((), lc.CLEANUP),                                  # cleanup while unconfigured
    ((lc.CONFIGURE,), lc.DEACTIVATE),                  # deactivate while inactive
    ((), 99), ((), 0), ((), 8), ((), 10), ((), 97),    # unknown, create, destroy, internal
])
def test_an_unavailable_transition_is_refused_with_the_reason_and_changes_nothing(
        path, transition):
    m, calls, steps = machine()
    for t in path:
        assert m.request(t)[0]
    before, n_calls, n_steps = m.state, len(calls), len(steps)
    ok, message = m.request(transition)
    assert not ok and f'id {transition}' in message and m.label in message
    assert (m.state, len(calls), len(steps)) == (before, n_calls, n_steps)


def test_labels_are_looked_up_first_and_only_among_the_available_ones():
    m, _, _ = machine()
    assert not m.request(0, 'activate')[0] and m.label == 'unconfigured'
    assert not m.request(0, 'transition_success')[0]
    assert not m.request(lc.CONFIGURE, 'no such label')[0]    # the label decides
    assert m.request(0, 'configure')[0] and m.label == 'inactive'
    assert m.request(0, 'shutdown')[0] and m.label == 'finalized'   # from inactive: id 6


def test_a_failed_callback_goes_back_and_an_error_through_errorprocessing():
    m, calls, steps = machine(activate=lc.FAILURE)
    m.request(lc.CONFIGURE)
    ok, message = m.request(lc.ACTIVATE)
    assert not ok and m.label == 'inactive' and 'refused' in message
    assert steps[-1].id == 31
    m, calls, steps = machine(activate=RuntimeError('boom'))
    m.request(lc.CONFIGURE)
    ok, message = m.request(lc.ACTIVATE)
    assert not ok and 'boom' in message and m.label == 'unconfigured'
    assert [(s.id, s.goal_label) for s in steps[-3:]] == [
        (3, 'activating'), (32, 'errorprocessing'), (60, 'unconfigured')]
    assert calls[-2:] == [('activate', 'inactive'), ('error', 'inactive')]


def test_an_error_whose_handling_fails_finalizes():
    m, _, steps = machine(configure='nonsense', error=lc.FAILURE)
    ok, _ = m.request(lc.CONFIGURE)
    assert not ok and m.label == 'finalized' and [s.id for s in steps] == [1, 12, 61]


def test_the_graph_is_rcl_lifecycles():
    assert len(lc.GRAPH) == 25
    assert {t.label for t in lc.GRAPH} == {'configure', 'cleanup', 'activate', 'deactivate',
                                           'shutdown', 'transition_success',
                                           'transition_failure', 'transition_error'}
    m, _, _ = machine()
    assert [(t.id, t.label, t.goal_label) for t in m.available()] == [
        (1, 'configure', 'configuring'), (5, 'shutdown', 'shuttingdown')]
