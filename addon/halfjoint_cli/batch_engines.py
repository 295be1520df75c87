"""Where the shots run: a local pool of processes, or a Dask distributed cluster.

An engine gets the shots' argument vectors (``scripts/halfjoint batch-shot ...``, the same
command everywhere) and calls back with each finished one's exit code and stdout; it only
places commands, it computes nothing. Dask was chosen over Slurm (docs/BATCH.md): one
``dask scheduler`` and any number of ``dask worker`` processes, no daemons as root, no
configuration file, and a worker that dies mid-shot has its task given to another worker.
"""

import subprocess
import uuid
from concurrent.futures import ThreadPoolExecutor, as_completed

from .main import UsageError

CONNECT_TIMEOUT_S = 5.0


def run_local(commands: dict, jobs: int, on_done) -> None:
    """``jobs`` shot processes at a time; each thread only waits for its process."""

    def one(argv):
        return subprocess.run(argv, stdin=subprocess.DEVNULL, capture_output=True, text=True)

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(one, argv): name for name, argv in commands.items()}
        for fut in as_completed(futures):
            p = fut.result()
            on_done(futures[fut], p.returncode, p.stdout, p.stderr)


def connect_dask(scheduler: str, timeout: float = CONNECT_TIMEOUT_S):
    """A Dask client, or UsageError naming the address within ``timeout`` seconds."""
    try:
        from distributed import Client
    except ImportError as exc:
        import sys

        raise UsageError(
            f"--engine dask needs Dask distributed in this Python ({sys.executable}): "
            "apt-get install python3-distributed (Debian; it is for /usr/bin/python3), "
            f"or pip install distributed ({exc})"
        ) from None
    try:
        return Client(scheduler, timeout=f"{timeout}s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise UsageError(
            f"cannot reach the Dask scheduler at {scheduler} within {timeout:g} s "
            f"(is `dask scheduler` running there?): {exc}"
        ) from None


def run_dask(commands: dict, client, on_done) -> None:
    """One Dask task per shot: ``subprocess.run`` of its command on whichever worker.

    ``pure=False`` and a fresh key per run: a task is never served from Dask's memory of an
    earlier batch; whether a shot is done is the shot command's own business (its key).
    """
    from distributed import as_completed as dask_completed

    run_id = uuid.uuid4().hex[:8]
    futures = {}
    for name, argv in commands.items():
        fut = client.submit(
            subprocess.run, argv, stdin=subprocess.DEVNULL, capture_output=True, text=True,
            key=f"halfjoint-shot-{name}-{run_id}", pure=False,
        )  # fmt: skip
        futures[fut] = name
    for fut in dask_completed(list(futures), loop=client.loop):
        name = futures[fut]
        try:
            p = fut.result()
        except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: the shot failed, go on
            on_done(name, 1, "", f"the engine gave up on the shot: {type(exc).__name__}: {exc}")
            continue
        on_done(name, p.returncode, p.stdout, p.stderr)
