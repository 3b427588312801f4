import signal

import pytest

from auv_common.ros import node_main


@pytest.fixture
def handlers():
    """The node's stop handlers, installed for the test and removed after it."""
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for s, h in old.items():
        signal.signal(s, h)


def test_a_repeat_soon_after_is_the_same_stop_a_later_one_exits_at_once(handlers,
                                                                        monkeypatch, capsys):
    now = [1000.0]
    exits: list[int] = []
    monkeypatch.setattr(node_main.time, 'monotonic', lambda: now[0])
    monkeypatch.setattr(node_main.os, '_exit', exits.append)
    stop = node_main._stop_on_signals()
    assert stop == []
    handler = signal.getsignal(signal.SIGINT)
    assert signal.getsignal(signal.SIGTERM) is handler
    handler(signal.SIGINT, None)                 # the terminal's Ctrl-C
    now[0] += 0.003
    handler(signal.SIGINT, None)                 # the same, forwarded by ros2 launch
    now[0] += node_main.REPEAT_WINDOW_S - 0.01
    handler(signal.SIGTERM, None)                # still the same stop
    assert stop == [signal.SIGINT] and exits == []
    assert capsys.readouterr().err == ''
    now[0] += 0.01                               # the stop takes too long for the sender
    handler(signal.SIGTERM, None)
    assert exits == [128 + signal.SIGTERM]
    assert 'SIGTERM again while stopping' in capsys.readouterr().err


def test_the_handler_raises_nothing(handlers, monkeypatch):
    """An exception raised in a signal handler surfaces wherever Python is, inside
    rclpy's C++ callbacks too, where it aborts the process."""
    monkeypatch.setattr(node_main.os, '_exit', lambda code: None)
    node_main._stop_on_signals()
    handler = signal.getsignal(signal.SIGINT)
    for _ in range(5):
        handler(signal.SIGINT, None)
