"""A real Dask cluster on this machine's loopback: ``dask scheduler`` and N ``dask worker`` processes.

For the tests and the benchmark that compare a campaign on a separate-process
cluster with the inline run, and as the worked example of starting one: every
listening socket (the scheduler, the workers, their HTTP servers) is bound to
127.0.0.1.
"""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
from collections.abc import Iterator
from typing import IO


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def loopback_cluster(workers: int = 2, log: IO | None = None, timeout: float = 60.0) -> Iterator[str]:
    """Start the scheduler and ``workers`` single-threaded workers; yield the scheduler address; stop them all.

    ``log`` receives their output (default: discarded).
    """
    from distributed import Client

    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = os.path.join(os.path.dirname(sys.executable), "dask")
    loopback = ["--no-dashboard", "--dashboard-address", "127.0.0.1:0"]
    # the workers import what this process can (its sys.path), as a cluster's workers have the same install
    environment = dict(os.environ, PYTHONPATH=os.pathsep.join(entry or os.getcwd() for entry in sys.path))
    output = dict(stdout=log or subprocess.DEVNULL, stderr=subprocess.STDOUT, env=environment)
    processes = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), *loopback],
                                  **output)]
    try:
        for _ in range(workers):
            processes.append(subprocess.Popen([dask, "worker", address, "--host", "127.0.0.1", "--nthreads", "1",
                                               "--no-nanny", *loopback], **output))
        with Client(address, timeout=f"{timeout}s") as client:
            client.wait_for_workers(workers, timeout=timeout)
        yield address
    finally:
        for process in reversed(processes):
            process.terminate()
        for process in reversed(processes):
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
