"""Child processes that end with their parent, however the parent ends (SIGKILL included).

A worker process (an environment worker of :mod:`spacerl.envs.subproc`, one SUMO copy each on
the traffic tasks) calls :func:`die_with_parent` first thing. Two mechanisms, because neither
covers every case alone:

* on Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)``: the kernel kills the worker the moment its
  parent dies, even while the worker is inside a long C call. The signal follows the parent
  *thread* that started the worker, so it is only asked for when that thread is the parent's
  main thread (a worker started from a short-lived thread would otherwise die with it);
* everywhere, a daemon thread that checks every ``poll`` seconds whether the parent is still
  the one that started the worker (``os.getppid()``; an orphan is re-parented to init or a
  subreaper), and ends the worker when it is not. It also catches a parent that died before
  the ``prctl`` call, and works under the ``fork`` and ``spawn`` start methods (under
  ``forkserver``, whose server is the worker's parent, it watches the starting process's pid).

A SUMO process that a worker drives over TraCI (``sumo=traci``) quits by itself when its
socket closes ("peer shutdown"), i.e. when the worker ends; but one that is still waiting for
its first connection (the worker died while starting it) would wait for ever. Such a program is
therefore started through :func:`dying_with_parent`, a small exec wrapper that asks for
PR_SET_PDEATHSIG in the program itself (the setting survives ``execve``).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

__all__ = ["die_with_parent", "PR_SET_PDEATHSIG"]

#: prctl option: the signal the calling process gets when its parent (thread) dies
PR_SET_PDEATHSIG = 1


def _set_pdeathsig(sig: int) -> bool:
    """``prctl(PR_SET_PDEATHSIG, sig)``; False where it is not available."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _watch(parent_pid: int, direct: bool, poll: float) -> None:
    while True:
        if (os.getppid() != parent_pid) if direct else not _alive(parent_pid):
            os._exit(1)
        time.sleep(poll)


def die_with_parent(parent_pid: int, pdeathsig: bool = True, poll: float = 0.5) -> None:
    """End this process when the process ``parent_pid`` (its parent) ends.

    ``pdeathsig``: also ask the kernel for SIGKILL on the parent's death (Linux; pass False
    when the parent started this process from a thread other than its main one).
    """
    direct = os.getppid() == parent_pid  # not so under forkserver, whose server forked us
    if pdeathsig and direct:
        _set_pdeathsig(signal.SIGKILL)
    if (os.getppid() != parent_pid) if direct else not _alive(parent_pid):  # it died before we got here
        os._exit(1)
    threading.Thread(target=_watch, args=(parent_pid, direct, poll), name="spacerl-parent-watch",
                     daemon=True).start()


#: the exec wrapper: ``python -S -c WRAPPER PPID PROGRAM ARGS...`` (no spacerl or site import: fast)
WRAPPER = (
    "import ctypes, os, signal, sys\n"
    "ppid, argv = int(sys.argv[1]), sys.argv[2:]\n"
    "try:\n"
    "    ctypes.CDLL(None).prctl(1, int(signal.SIGKILL), 0, 0, 0)\n"
    "except (OSError, AttributeError):\n"
    "    pass\n"
    "if os.getppid() != ppid:\n"
    "    sys.exit(1)\n"
    "os.execvp(argv[0], argv)\n"
)


def dying_with_parent(cmd: list[str]) -> list[str]:
    """``cmd`` (a program and its arguments) wrapped so that the program is killed when the
    calling process dies (Linux; elsewhere ``cmd`` unchanged)."""
    if not sys.platform.startswith("linux") or not sys.executable:
        return list(cmd)
    return [sys.executable, "-S", "-c", WRAPPER, str(os.getpid()), *cmd]


def started_from_main_thread() -> bool:
    """Whether the calling thread is the main thread (where PR_SET_PDEATHSIG is safe to ask for)."""
    return threading.current_thread() is threading.main_thread()
