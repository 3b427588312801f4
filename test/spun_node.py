"""An rclpy node of the test process on its own context and domain, spun on a thread:
the base of the tests' observers. Subclasses create their subscriptions on ``self.node``
and call :meth:`start` when they are ready."""
from __future__ import annotations

import threading

import rclpy
from rclpy.executors import SingleThreadedExecutor


class SpunNode:
    def __init__(self, name: str, domain: int, namespace: str = '/auv') -> None:
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node(name, namespace=namespace, context=self.ctx)
        self.errors: list[str] = []     # raised while spinning (the observer's own faults)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self._thread = threading.Thread(target=self._spin, daemon=True)

    def start(self) -> None:
        self.executor.add_node(self.node)
        self._thread.start()

    def _spin(self) -> None:
        while self.ctx.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception as exc:   # noqa: BLE001 - kept: a test may fail on it
                if not self.ctx.ok():  # shutting down
                    return
                self.errors.append(repr(exc))

    def close(self) -> None:
        rclpy.try_shutdown(context=self.ctx)
        self._thread.join(timeout=5)
        self.node.destroy_node()
