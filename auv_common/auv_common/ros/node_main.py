"""The one ``main()`` of every project node: init, build, spin, clean stop, exit code.

A node whose start parameters are invalid logs the reason and exits with status 2
instead of a traceback. SIGINT and SIGTERM end the spin (a repeat within a moment is the
same stop; one later ends the process at once); the node's ``close()`` then runs while
the context is still up, so it can still publish (the controller's last zero wrench) and
wait for acknowledgements.
"""
from __future__ import annotations

import os
import signal
import sys
import time
from typing import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

EXECUTORS = ('events', 'single')
# a second stop signal this soon after the first is the same request (ros2 launch forwards
# the terminal's Ctrl-C to nodes the terminal signalled too)
REPEAT_WINDOW_S = 2.0


def make_executor(kind: str | None = None) -> Executor:
    """The executor named by ``kind`` or $AUV_EXECUTOR: 'events' (default:
    rclpy.experimental.EventsExecutor, measured here about 1.8x the lockstep rate of the
    standard one) or 'single' (rclpy's SingleThreadedExecutor)."""
    kind = kind or os.environ.get('AUV_EXECUTOR', 'events')
    if kind not in EXECUTORS:
        raise ValueError(f'AUV_EXECUTOR must be one of {", ".join(EXECUTORS)}, got {kind!r}')
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    return SingleThreadedExecutor()


def wait_for_acks(*publishers, timeout_s: float = 2.0) -> None:
    """Before a node exits: wait (up to ``timeout_s`` each) until every reliable
    subscriber, the recorder included, has acknowledged the last messages, so a normal
    stop loses nothing. A context already shut down by a signal has nothing to wait for."""
    from rclpy.duration import Duration
    for pub in publishers:
        try:
            pub.wait_for_all_acked(Duration(seconds=timeout_s))
        except Exception:       # noqa: BLE001 - rclpy raises various types once shut down
            return


def _stop_on_signals() -> list[int]:
    """SIGINT and SIGTERM append to the returned list (the spin loop's stop flag).

    A repeat within REPEAT_WINDOW_S of the first is the same stop and changes nothing:
    ``ros2 launch`` passes a terminal's Ctrl-C on to every node, which the terminal has
    signalled already. A later one means the stop takes too long for whoever sends it:
    the process says so and exits at once with 128 + the signal's number (close() sends
    the controller's last zero wrench before it waits for anything). No exception is
    raised from the handler: Python runs it wherever the main thread is, inside rclpy's
    C++ callbacks too, where an exception aborts the process."""
    received: list[int] = []
    first: list[float] = []

    def handler(signum, _frame) -> None:
        now = time.monotonic()
        if not received:
            received.append(signum)
            first.append(now)
        elif now - first[0] >= REPEAT_WINDOW_S:
            sys.stderr.write(f'{signal.Signals(signum).name} again while stopping: exiting '
                             'now, before the node finished closing\n')
            sys.stderr.flush()
            os._exit(128 + signum)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, handler)
    return received


def run_node(factory: Callable[[], Node], args=None) -> None:
    # our handlers, not rclpy's: rclpy's shut the context down before close() could
    # publish a last message
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = _stop_on_signals()
    node: Node | None = None
    status = 0
    try:
        try:
            node = factory()
        except (ValueError, ParameterException) as exc:   # ours, or rclpy's range checks
            rclpy.logging.get_logger('auv').error(f'invalid parameters: {exc}')
            status = 2
            return
        executor = make_executor()
        executor.add_node(node)
        done = getattr(node, 'done', None)      # a Future the node completes to stop
        # spin_once in a loop rather than spin() or spin_until_future_complete(): with
        # rclpy 7.1.6's EventsExecutor those two neither return on SIGINT nor notice a
        # future completed by a callback (and busy-wait); spin_once does both.
        while rclpy.ok() and not stop and not (done is not None and done.done()):
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # rclpy 7.1.6's EventsExecutor can raise from spin_once while a signal shuts the
        # context down; that is a normal stop. Anything else is a real error.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if callable(close):
                close()
            node.destroy_node()
        rclpy.try_shutdown()
        # the node is done: a late repeat of the stop (launch's forwarded Ctrl-C) must not
        # kill the process on its way out (Python restores the default action of signals
        # with Python handlers as it finalises; ignored ones stay ignored)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        if status:
            sys.exit(status)
