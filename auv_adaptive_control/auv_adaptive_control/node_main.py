"""The one ``main()`` of every project node: init, build, spin, clean stop, exit code.

A node whose start parameters are invalid logs the reason and exits with status 2
instead of a traceback. SIGINT and SIGTERM (rclpy installs handlers for both) end the
spin; ``on_shutdown`` hooks of the node run before the context goes away.
"""
from __future__ import annotations

import os
import sys
from typing import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

EXECUTORS = ('events', 'single')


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


def run_node(factory: Callable[[], Node], args=None) -> None:
    rclpy.init(args=args)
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
        while rclpy.ok() and not (done is not None and done.done()):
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
        if status:
            sys.exit(status)
