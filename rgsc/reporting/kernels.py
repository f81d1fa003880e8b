"""The Jupyter kernels a report rebuild runs its notebooks on: one per notebook, each talking
over Unix sockets named after a connection file of its own, in a folder of the rebuild's.

    kernels = Kernels()
    pm.execute_notebook(..., kernel_manager_class=kernels.manager("01_table1_gym_pendulum"))
    kernels.close()   # kills a kernel still running (an interrupted rebuild), removes the folder
"""

from __future__ import annotations

import os
import signal
import tempfile
import threading
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any


class Kernels:
    """One rebuild's kernels: their connection files and sockets in a private folder
    (:attr:`folder`), and the kernels started so far, so that :meth:`close` can stop those
    still running when the rebuild is interrupted (a notebook that ends shuts its own down)."""

    def __init__(self) -> None:
        self._folder = tempfile.TemporaryDirectory(prefix="rgsc-kernels-")
        self.folder = Path(self._folder.name)
        # Held while a kernel launches, so that close() either sees it or stops it starting.
        self._lock = threading.Lock()
        self._started: list[Any] = []
        self._closed = False

    def manager(self, name: str) -> type:
        """The kernel manager class for notebook ``name`` (papermill's ``kernel_manager_class``)."""
        return _local_kernel_manager(self.folder / f"{name}.json", self)

    def close(self) -> None:
        """Kill every kernel still running, with what it started; remove the folder. No
        kernel starts afterwards."""
        with self._lock:
            self._closed = True
            started = list(self._started)
        for km in started:
            process = getattr(km.provisioner, "process", None)
            if process is not None and process.poll() is None:
                try:  # a kernel leads a session of its own: its pid is its process group's
                    os.killpg(process.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        self._folder.cleanup()

    async def _launch(self, km: Any, launch: Callable[[], Awaitable[None]]) -> None:
        """Launch ``km``'s kernel (``launch``) unless :meth:`close` came first."""
        with self._lock:
            if self._closed:
                raise RuntimeError("the rebuild is over: no kernel starts")
            await launch()
            self._started.append(km)


def _local_kernel_manager(connection_file: Path, kernels: Kernels) -> type:
    """A kernel manager that talks to its kernel over Unix sockets (IPC) instead of TCP on
    localhost: the kernel is on this machine anyway, and over TCP without CurveZMQ keys every
    kernel prints "running over TCP without encryption". Its connection file is
    ``connection_file`` and its sockets ``<connection_file less .json>-ipc-<n>``, so kernels
    given different files never share a socket. It also shuts a finished kernel down without
    interrupting it first (see below)."""
    from jupyter_client.manager import AsyncKernelManager

    class LocalKernelManager(AsyncKernelManager):
        def __init__(self, **kwargs: Any) -> None:
            kwargs.setdefault("transport", "ipc")
            # Without a connection file of its own, every kernel's sockets would be
            # kernel-ipc-<n> in the working folder, <n> the first numbers with no file yet:
            # two kernels started at once would pick the same ones.
            kwargs.setdefault("connection_file", str(connection_file))
            super().__init__(**kwargs)

        async def _async_launch_kernel(self, kernel_cmd: list[str], **kw: Any) -> None:
            launch = super()._async_launch_kernel
            await kernels._launch(self, lambda: launch(kernel_cmd, **kw))

        async def _async_interrupt_kernel(self) -> None:
            # jupyter_client's shutdown sends SIGINT before its shutdown request. Papermill
            # shuts a kernel down only after its last cell, so the interrupt has nothing to
            # stop, and a kernel it catches between two iterations logs "KeyboardInterrupt
            # caught in kernel" although the notebook succeeded. A cell that runs too long is
            # interrupted by nbclient's own timeout, not through here.
            if self.shutting_down:
                return
            await super()._async_interrupt_kernel()

    return LocalKernelManager
