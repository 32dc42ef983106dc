"""The fuzz harness itself (:mod:`.harness`): the children come from the fork server, never
from the (multi-threaded) test process, so no ``fork()`` of a process with threads happens in
it (Python >= 3.12 warns there, DeprecationWarning, and a child can deadlock on a lock a
thread held); a case past its time is killed, one past its memory gets a MemoryError."""

from __future__ import annotations

import os
import threading
import warnings

from .cases import allocate_case, sleep_case, whoami_case
from .harness import MEMORY_BOUND, run_many


def test_children_are_not_forked_from_the_test_process_even_with_threads_running() -> None:
    stop = threading.Event()
    busy = threading.Thread(target=stop.wait, daemon=True)  # a second thread in this process
    busy.start()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            got = run_many([(whoami_case, ()), (whoami_case, ())])
    finally:
        stop.set()
        busy.join()
    assert [w for w in caught if issubclass(w.category, DeprecationWarning)] == []
    for r in got:
        assert r["outcome"] == "exit", r
        assert r["parent"] != os.getpid() and r["pid"] != os.getpid()  # the fork server's
    assert got[0]["parent"] == got[1]["parent"]  # one server for all


def test_a_case_past_its_time_is_killed() -> None:
    [r] = run_many([(sleep_case, (30.0,))], time_bound_s=1.0)
    assert r["outcome"] == "timeout" and 1.0 <= r["seconds"] < 10.0, r


def test_a_case_past_its_memory_gets_a_memory_error() -> None:
    [big, small] = run_many([(allocate_case, (MEMORY_BOUND + 2**28,)), (allocate_case, (2**26,))])
    assert big["outcome"] == "memory", big
    assert small["outcome"] == "exit", small
