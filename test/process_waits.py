"""Waiting on node processes in system tests: the shared wait (auv_common.testing) that
also fails at once, with every process's log tail, when one of them exits."""
from typing import Callable

from auv_bringup.processes import NodeProcess
from auv_common import testing


def wait_until(predicate: Callable[[], bool], timeout: float, what: str,
               procs: dict[str, NodeProcess], poll: float = testing.POLL_S) -> None:
    """Poll ``predicate`` every ``poll`` s; fail with every process's log tail if one of
    ``procs`` exits or ``timeout`` s pass first."""
    def logs() -> str:
        return '\n'.join(f'--- {n}\n{p.log_tail()}' for n, p in procs.items())

    def ready() -> bool:
        dead = {n: p.poll() for n, p in procs.items() if p.poll() is not None}
        if dead:
            raise AssertionError(f'exited: {dead} waiting for {what}\n{logs()}')
        return predicate()

    testing.wait_until(ready, timeout, what, detail=logs, poll=poll)


def started_threads(proc: NodeProcess, timeout: float = 20.0) -> list[int]:
    """The thread ids of a node process once rclpy and Fast DDS have started their
    threads (more than 3); fails with its log if it exits or ``timeout`` s pass first."""
    import os
    tasks: list[str] = []

    def started() -> bool:
        nonlocal tasks
        tasks = os.listdir(f'/proc/{proc.pid}/task')
        return len(tasks) > 3

    wait_until(started, timeout, 'the node to start its threads', {proc.name: proc})
    return [int(t) for t in tasks]
