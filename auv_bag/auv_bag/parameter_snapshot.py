"""Reads the parameters of the nodes in a namespace through their parameter services.

A service call needs an executor to deliver its answer, and the answer may take long
(a node busy, stopped, or gone): so the reader has its own hidden node, executor and
thread, apart from whatever it reports to. A node is read at first sight and again after
each of its changes on /parameter_events; every change of what is known is handed to
``on_change`` as a complete snapshot (fully qualified node name -> parameter values).
"""
from __future__ import annotations

import array
import threading
import time
from typing import Any, Callable

from rcl_interfaces.msg import ParameterEvent
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import qos_profile_parameter_events

from auv_common.ros import topics

from .recorder_core import own_parameters

SCAN_PERIOD_S = 0.5
CALL_TIMEOUT_S = 2.0
RETRY_S = 5.0           # a node that did not answer is asked again after this long

Snapshot = dict[str, dict[str, Any]]


def _plain(value: Any) -> Any:
    """A parameter value as JSON can hold it (arrays become lists)."""
    if isinstance(value, (array.array, tuple, list)):
        return list(value)
    if isinstance(value, bytes):
        return list(value)
    return value


class ParameterSnapshotReader:
    """Keeps a snapshot of the parameters of every visible node in ``namespace`` except
    ``skip`` (fully qualified names) and hidden nodes (a name starting with ``_``)."""

    def __init__(self, context: Context, namespace: str, skip: set[str],
                 on_change: Callable[[Snapshot], None],
                 warn: Callable[[str], None]) -> None:
        self._namespace = namespace
        self._skip = skip
        self._on_change = on_change
        self._warn = warn
        self.snapshot: Snapshot = {}
        self._dirty: set[str] = set()
        self._retry_at: dict[str, float] = {}
        self._clients: dict[str, AsyncParameterClient] = {}
        self._stop = threading.Event()
        # no global arguments: a launch file's `-r __node:=recorder` would otherwise rename
        # this node too, and two nodes of one name confuse the graph and rosout
        self._node = Node('_recorder_parameter_reader', namespace=namespace, context=context,
                          start_parameter_services=False, use_global_arguments=False)
        self._node.create_subscription(ParameterEvent, topics.PARAMETER_EVENTS,
                                       self._on_event, qos_profile_parameter_events)
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self._node)
        self._thread = threading.Thread(target=self._run, name='parameter-reader',
                                        daemon=True)
        self._thread.start()

    def _on_event(self, event: ParameterEvent) -> None:
        if event.node in self.snapshot:
            self._dirty.add(event.node)

    def _visible_nodes(self) -> list[str]:
        ns = self._namespace.rstrip('/')
        out = []
        for name, node_ns in self._node.get_node_names_and_namespaces():
            fqn = f'{node_ns.rstrip("/")}/{name}'
            if node_ns.rstrip('/') == ns and not name.startswith('_') and fqn not in self._skip:
                out.append(fqn)
        return out

    def _run(self) -> None:
        next_scan = 0.0
        while not self._stop.is_set():
            try:
                self._executor.spin_once(timeout_sec=0.1)
                if time.monotonic() < next_scan:
                    continue
                next_scan = time.monotonic() + SCAN_PERIOD_S
                now = time.monotonic()
                wanted = [n for n in self._visible_nodes()
                          if (n not in self.snapshot or n in self._dirty)
                          and self._retry_at.get(n, 0.0) <= now]
                changed = False
                for fqn in wanted:
                    if self._stop.is_set():
                        return
                    client = self._client(fqn)
                    if not client.services_are_ready():
                        continue            # not discovered yet: asked at the next scan
                    self._dirty.discard(fqn)
                    values = self._read(fqn, client)
                    if values is None:      # busy, stopped or gone: not before RETRY_S
                        self._retry_at[fqn] = time.monotonic() + RETRY_S
                        continue
                    if values != self.snapshot.get(fqn):
                        self.snapshot[fqn] = values
                        changed = True
                if changed:
                    self._on_change({k: dict(v) for k, v in self.snapshot.items()})
            except Exception as exc:    # noqa: BLE001 - a shutdown context, a node gone
                if self._stop.is_set() or not self._node.context.ok():
                    return
                self._warn(f'reading node parameters failed: {exc}')

    def _call(self, future: Any) -> Any:
        """The service's answer, or None after CALL_TIMEOUT_S or on close (short spins,
        so a close never waits for a node that does not answer)."""
        deadline = time.monotonic() + CALL_TIMEOUT_S
        while not future.done() and not self._stop.is_set() and time.monotonic() < deadline:
            self._executor.spin_once(timeout_sec=0.05)
        if not future.done():
            future.cancel()
            return None
        return future.result()

    def _client(self, fqn: str) -> AsyncParameterClient:
        client = self._clients.get(fqn)
        if client is None:
            client = self._clients[fqn] = AsyncParameterClient(self._node, fqn)
        return client

    def _read(self, fqn: str, client: AsyncParameterClient) -> dict[str, Any] | None:
        """The node's parameter values, or None if it does not answer."""
        listed = self._call(client.list_parameters())
        if listed is None:
            self._warn(f'{fqn} did not answer list_parameters in {CALL_TIMEOUT_S} s')
            return None
        names = sorted(listed.result.names)
        got = self._call(client.get_parameters(names)) if names else None
        if names and got is None:
            self._warn(f'{fqn} did not answer get_parameters in {CALL_TIMEOUT_S} s')
            return None
        values = got.values if got is not None else []
        return {n: _plain(parameter_value_to_python(v)) for n, v in zip(names, values)}

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=CALL_TIMEOUT_S * 3)
        self._executor.shutdown(timeout_sec=0)
        self._node.destroy_node()


__all__ = ['ParameterSnapshotReader', 'Snapshot', 'own_parameters']
