"""A Dask preload for the worker processes of the sweep's LocalCluster: ``dask_setup`` makes a
worker ignore SIGINT, so a Ctrl-C at the terminal (sent to the whole process group) reaches only
the sweep's own process, which saves its rows and closes the cluster, instead of printing a
KeyboardInterrupt traceback from every worker. Imports only the standard library."""

from __future__ import annotations

import signal
import threading

__all__ = ["dask_setup"]


def dask_setup(worker) -> None:
    """Return None after making this worker process ignore SIGINT (main thread only)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
