"""A helper of the GIL-release tests: a second Python thread that must make progress while a
compiled call runs."""

import threading
import time


def progress_during(call):
    """Runs `call` while a second thread ticks; returns the call's duration and the ticks taken
    while it ran (the ticker is known to be ticking before the call starts)."""
    ticks = []
    stop = threading.Event()
    started = threading.Event()

    def ticker():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            started.set()
            time.sleep(0.001)

    t = threading.Thread(target=ticker)
    t.start()
    started.wait()
    start = time.perf_counter()
    call()
    elapsed = time.perf_counter() - start
    stop.set()
    t.join()
    return elapsed, [x for x in ticks if start < x < start + elapsed]
