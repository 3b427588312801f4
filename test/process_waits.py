"""Waiting on node processes in system tests: one helper for every test file."""
import time
from typing import Callable

from auv_sim_plant.processes import NodeProcess


def wait_until(predicate: Callable[[], bool], timeout: float, what: str,
               procs: dict[str, NodeProcess]) -> None:
    """Poll ``predicate``; fail with every process's log tail if one of ``procs`` exits or
    ``timeout`` s pass first."""
    deadline = time.monotonic() + timeout
    while not predicate():
        dead = {n: p.poll() for n, p in procs.items() if p.poll() is not None}
        if dead or time.monotonic() > deadline:
            logs = '\n'.join(f'--- {n}\n{p.log_tail()}' for n, p in procs.items())
            raise AssertionError(f'{"exited: " + str(dead) if dead else "timed out"} '
                                 f'waiting for {what}\n{logs}')
        time.sleep(0.05)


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
