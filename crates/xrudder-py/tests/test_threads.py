"""The GIL is released during runs, progress is reported, and Ctrl-C stops a run."""

import _thread
import threading
import time

import pytest

import xrudder


@pytest.fixture(scope="module")
def long_scenario(root):
    # 1,800 s of the lake scenario (waves and current): about a second of computing.
    return xrudder.Scenario.from_file(root / "scenarios/lake-heading.toml", {"duration_s": 1800.0})


def test_gil_released_during_simulate(long_scenario):
    count = 0
    running = True

    def spin():
        nonlocal count
        while running:
            count += 1

    t = threading.Thread(target=spin)
    t.start()
    # The spinner's free-running rate, while this thread sleeps (its GIL released).
    time.sleep(0.05)
    c0, t0 = count, time.perf_counter()
    time.sleep(0.3)
    rate = (count - c0) / (time.perf_counter() - t0)
    before = count
    t0 = time.perf_counter()
    run = xrudder.simulate(long_scenario, "lqr")
    wall = time.perf_counter() - t0
    during = count - before
    running = False
    t.join()
    assert len(run.data) == 18001
    # A call that held the GIL would leave the spinner a few switch intervals (5 ms each)
    # of the call; released, it runs at its free rate apart from the progress wake-ups and
    # the final copy into numpy. Measured: 0.69–0.87 of the free rate; a stand-in call that
    # held the GIL for 0.1–0.5 s left the spinner 80–155 thousand increments, against the
    # millions of a released one.
    assert wall > 0.2
    assert during > 0.4 * rate * wall, (during, rate, wall)


def test_progress_callback(long_scenario):
    seen = []
    xrudder.simulate(long_scenario, "lqr", progress=lambda done, total: seen.append((done, total)))
    assert seen, "no progress reported"
    assert all(total == 18001 for _, total in seen)
    dones = [d for d, _ in seen]
    assert dones == sorted(dones)


def test_progress_exception_stops_the_run(long_scenario):
    def boom(done, total):
        raise RuntimeError("stop here")

    t0 = time.perf_counter()
    with pytest.raises(RuntimeError, match="stop here"):
        xrudder.simulate(long_scenario, "lqr", progress=boom)
    assert time.perf_counter() - t0 < 0.5


def test_ctrl_c_stops_montecarlo(root):
    scn = xrudder.Scenario.from_file(root / "scenarios/paper-heading.toml")
    timer = threading.Timer(0.3, _thread.interrupt_main)  # as Ctrl-C: SIGINT's handler
    timer.start()
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        # 3,000 cases: tens of seconds if it were not stopped.
        xrudder.montecarlo(scn, runs=1000)
    elapsed = time.perf_counter() - t0
    timer.join()
    assert elapsed < 2.0, elapsed
    # The module still works afterwards.
    assert len(xrudder.montecarlo(scn, runs=2, controllers=["lqr"]).runs) == 2


def test_ctrl_c_stops_simulate(long_scenario):
    timer = threading.Timer(0.1, _thread.interrupt_main)
    timer.start()
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        xrudder.simulate(long_scenario, "l1ac")
    timer.join()
    assert time.perf_counter() - t0 < 0.5
