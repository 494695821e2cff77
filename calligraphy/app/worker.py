"""A call with a deadline: ``call(seconds, fn, *args)`` runs ``fn(*args)`` in a worker process of its
own and gives back its value or raises its exception, or kills it once ``seconds`` have passed.

Why a process: a write runs in the calling thread, and Python cannot stop a thread; one given up on at
the deadline would go on computing (and taking Warp's launch lock, envs/warp_bridge.py) until its write
ends, so a page sent slow writes would fill up with them.  A process is killed at once, its memory, its
threads and the locks they hold with it.  Why a fork server (multiprocessing's ``forkserver``): a fork
of the page's own process would inherit gradio's threads' locks mid-hold, torch's OpenMP pool (which
does not survive a fork) and a CUDA context (which cannot be used after one); a fresh interpreter
each request (``spawn``) imports torch and Warp again, seconds on the 2-core CPU.  The fork server is
started once, single-threaded, imports the writer (torch and Warp imported, neither started: no
thread, no CUDA) and forks each worker from itself, so a worker starts in milliseconds, clean.
This module imports nothing heavy: the page's command line starts the server before it loads gradio.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.forkserver
import os
import pickle
import signal
import threading
import traceback

__all__ = ["TimeLimitExceeded", "WorkerDied", "call", "start_server", "stop_all"]

# what the fork server imports once, for every worker to have: the page's writes (torch, Warp, the writers)
PRELOAD = ["calligraphy.app.request"]
EXIT_GRACE_S = 5.0  # a worker that has answered is left this long to exit by itself before it is killed
_CONTEXT = multiprocessing.get_context("forkserver")
_RUNNING: set = set()  # the workers under way, for stop_all
_RUNNING_LOCK = threading.Lock()  # requests start and end workers from gradio's threads


class TimeLimitExceeded(Exception):
    """The call took longer than its ``seconds``; its worker is killed."""


class WorkerDied(RuntimeError):
    """The worker ended without answering (killed from outside, out of memory, a crash in native code)."""


def start_server() -> None:
    """Start the fork server, importing PRELOAD in the background (a no-op once it runs); every call starts it."""
    multiprocessing.forkserver.set_forkserver_preload(PRELOAD)  # read when the server starts, not after
    multiprocessing.forkserver.ensure_running()


def call(seconds: float, fn, *args):
    """``fn(*args)`` (both picklable, ``fn`` a module's function) in a worker: its value, or its exception
    raised here, or TimeLimitExceeded once it has run ``seconds`` (counted from the worker's start, not
    from the fork server's first imports)."""
    start_server()
    receive, send = _CONTEXT.Pipe(duplex=False)
    worker = _CONTEXT.Process(target=work, args=(send, fn, args), daemon=True)  # daemon: killed when the page exits
    with _RUNNING_LOCK:
        _RUNNING.add(worker)
    reply, grace_s = None, 0.0  # the worker is killed at once unless it answered
    try:
        worker.start()
        send.close()  # the worker holds its own end: its end, answered or not, wakes the poll below
        if not receive.poll(seconds):
            raise TimeLimitExceeded(seconds)
        reply, grace_s = received(receive), EXIT_GRACE_S
    finally:
        stop(worker, grace_s)
        send.close()
        receive.close()
        with _RUNNING_LOCK:
            _RUNNING.discard(worker)
    if reply is None:
        raise WorkerDied(f"its worker process ended with exit code {worker.exitcode}, answering nothing")
    answered, value = reply
    if answered:
        return value
    raise value


def received(receive):
    """The worker's answer, or None where it ended without one."""
    try:
        return receive.recv()
    except EOFError:
        return None


def stop(worker, grace_s: float = 0.0) -> None:
    """Wait up to ``grace_s`` for the worker to end, then kill it and every process it started (its group)."""
    if worker.pid is None:  # never started
        return
    worker.join(grace_s)
    if worker.is_alive():
        try:
            os.killpg(worker.pid, signal.SIGKILL)  # ffmpeg (writing.mp4) too, not only the worker
        except ProcessLookupError:  # killed before it made its group
            pass
        worker.kill()
    worker.join()


def stop_all() -> None:
    """Kill every worker under way: the page is stopping, and its request folders go next."""
    with _RUNNING_LOCK:
        workers = list(_RUNNING)
    for worker in workers:
        stop(worker)


def work(send, fn, args) -> None:
    """The worker: ``fn(*args)`` and the answer, (True, value) or (False, the exception), sent back."""
    os.setpgid(0, 0)  # a group of its own: a kill at the deadline reaches what it starts
    try:
        answer = (True, fn(*args))
    except BaseException as e:  # every exception is the caller's to see, as if raised there
        answer = (False, sendable(e))
    send.send(answer)
    send.close()


def sendable(e: BaseException) -> BaseException:
    """The exception with its traceback as a note (the traceback itself does not cross), or, where it does
    not survive pickling (an exception class whose arguments are not its constructor's), a RuntimeError
    holding the traceback's text."""
    text = "".join(traceback.format_exception(e))
    try:
        pickle.loads(pickle.dumps(e))
    except Exception:  # any exception's pickling may fail in its own way
        return RuntimeError(f"the worker raised, unpicklable:\n{text}")
    e.add_note(f"in the worker process:\n{text}")
    return e
