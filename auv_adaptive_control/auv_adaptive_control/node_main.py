"""The one ``main()`` of every project node: init, build, spin, clean stop, exit code.

A node whose start parameters are invalid logs the reason and exits with status 2
instead of a traceback. SIGINT and SIGTERM (rclpy installs handlers for both) end the
spin; ``on_shutdown`` hooks of the node run before the context goes away.
"""
from __future__ import annotations

import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node


def run_node(factory: Callable[[], Node], args=None) -> None:
    rclpy.init(args=args)
    node: Node | None = None
    status = 0
    try:
        try:
            node = factory()
        except ValueError as exc:
            rclpy.logging.get_logger('auv').error(f'invalid parameters: {exc}')
            status = 2
            return
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        done = getattr(node, 'done', None)      # a Future the node completes to stop
        if done is not None:
            executor.spin_until_future_complete(done)
        else:
            executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if callable(close):
                close()
            node.destroy_node()
        rclpy.try_shutdown()
        if status:
            sys.exit(status)
