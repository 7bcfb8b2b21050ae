"""Where shards run: a local process pool over all cores (the default), or a Ray cluster.

Each worker process runs one shard at a time, and each shard runs its episodes with two
threads (:mod:`maya_mj.generation.episode`). Workers ignore Ctrl-C and leave on SIGTERM
through Python's exit path, so that an interrupted shard deletes its temporary file. The
parent, on Ctrl-C or SIGTERM, stops its workers before it exits: killed without that, it
left them running their episodes, orphans, for as long as their shards took. A parent
killed outright (SIGKILL, the OOM killer) cannot stop them, so each worker and the progress
manager also follow it: Linux sends them SIGTERM when it dies (``PR_SET_PDEATHSIG``), and
elsewhere a watcher thread notices within a second that their parent is gone.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager
from multiprocessing.managers import SyncManager

from maya_mj.generation.shards import generate_shard, remove_partial_shards
from maya_mj.record.cli import sigterm_exits

PR_SET_PDEATHSIG = 1  # linux/prctl.h
ORPHAN_GRACE = 10.0  # s an orphaned worker gets to clean up before it leaves regardless


def _follow_parent() -> None:
    """End this process with SIGTERM (through Python's exit path) when its parent dies."""
    parent = os.getppid()
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    if os.getppid() != parent:  # it died before the request took hold
        os.kill(os.getpid(), signal.SIGTERM)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os.kill(os.getpid(), signal.SIGTERM)  # through Python's exit path, as above
        # A pool's worker loop catches the exit of the task it runs and waits for the next,
        # which will never come: leave for good once the task's cleanup has had its time.
        time.sleep(ORPHAN_GRACE)
        os._exit(1)

    threading.Thread(target=watch, name="follow-parent", daemon=True).start()


def _ignore_interrupts() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _follow_parent()


def _shard_in_worker(cfg: dict, shard: dict, progress) -> dict:
    """:func:`generate_shard` as a pool's task. On SIGTERM the shard's own cleanup runs (its
    temporary file is deleted), then the worker leaves: the pool's loop would catch the exit
    as the task's result and start the next shard queued for it."""
    try:
        return generate_shard(cfg, shard, progress)
    except SystemExit:
        os._exit(1)


def _exit_once(signum, frame) -> None:
    """A worker's SIGTERM: leave through Python's exit path, once. The pool signals every
    worker again when the first one leaves, and a second exit raised inside the shard's
    cleanup would leave its temporary file."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    sys.exit(1)


def _worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _exit_once)
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    _follow_parent()


@contextmanager
def _signals_held() -> Iterator[None]:
    """Ctrl-C and SIGTERM ignored while the block runs (the parent's cleanup after the
    first of them: a second, pressed in impatience, must not cut it short)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = {n: signal.signal(n, signal.SIG_IGN) for n in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for number, handler in before.items():
            signal.signal(number, handler)


def run_local(
    cfg: dict, shards: list[dict], workers: int | None, on_sequences: Callable[[int], None]
) -> Iterator[dict]:
    """Yield each shard's sidecar as it completes."""
    context = multiprocessing.get_context("spawn")
    workers = workers or os.cpu_count() or 1
    # The manager carries the workers' progress; it, too, must outlive a Ctrl-C.
    manager = SyncManager(ctx=context)
    manager.start(_ignore_interrupts)
    with manager, sigterm_exits():
        progress = manager.Queue()
        pool = ProcessPoolExecutor(
            max_workers=min(workers, len(shards)), mp_context=context, initializer=_worker_init
        )
        try:
            pending = {pool.submit(_shard_in_worker, cfg, shard, progress) for shard in shards}
            while pending:
                done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                while not progress.empty():
                    on_sequences(progress.get())
                for future in done:
                    yield future.result()
            while not progress.empty():
                on_sequences(progress.get())
        except BaseException:
            with _signals_held():
                _stop_workers(pool)
                # A worker stopped at a point its own cleanup does not cover (between
                # creating its temporary file and guarding it) leaves no partial shard.
                remove_partial_shards(cfg["out"])
            raise
        pool.shutdown(wait=True)


def _stop_workers(pool: ProcessPoolExecutor, grace: float = 30.0) -> None:
    """Stop the pool's running shards: SIGTERM makes each worker exit through Python, so
    that its shard's temporary file is deleted; one still there after ``grace`` s (all
    of them together) is killed, and not waited for past a few seconds more (a write
    stuck on a stalled disk)."""
    processes = list((pool._processes or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    deadline = time.monotonic() + grace
    for process in processes:
        process.join(timeout=max(deadline - time.monotonic(), 0.0))
    for process in processes:
        if process.is_alive():
            process.kill()
            process.join(timeout=5.0)


def run_ray(
    cfg: dict, shards: list[dict], address: str | None, on_sequences: Callable[[int], None]
) -> Iterator[dict]:
    """The same shards as Ray tasks, one CPU each; ``address=None`` starts a local Ray."""
    try:
        import ray
    except ImportError as error:
        raise RuntimeError("executor=ray needs Ray: pip install 'maya-seer[ray]'") from error
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    try:
        remote = ray.remote(num_cpus=1)(generate_shard)
        pending = [remote.remote(cfg, shard) for shard in shards]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            meta = ray.get(done[0])
            on_sequences(meta["sequences"])
            yield meta
    except BaseException:
        # A cancelled task gets a KeyboardInterrupt and deletes its shard's temporary file
        # (a forced cancel kills its worker past that); those that do not end in time are
        # forced.
        pending = locals().get("pending", [])
        for ref in pending:
            ray.cancel(ref)
        _, stuck = (
            ray.wait(pending, num_returns=len(pending), timeout=10.0) if pending else ([], [])
        )
        for ref in stuck:
            ray.cancel(ref, force=True)
        if started:  # a local Ray writes where this process does
            remove_partial_shards(cfg["out"])
        raise
    finally:
        if started:
            ray.shutdown()
