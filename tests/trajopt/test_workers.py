"""The flights of a mission planned on worker processes (trajopt.mission.workers): the same
result as in one process, errors raised in the caller as themselves, the caller's time limit
and memory cap carried into the workers."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from constraints import InfeasibleError, InputError, TimeLimitError, check_time, time_limit
from constraints.budget import check_memory, memory_cap, set_memory_cap
from trajopt.mission import MissionOptions, plan_mission
from trajopt.mission import plan as mission_plan
from trajopt.mission.workers import LoopJobs, resolve_workers, run_all, shutdown

ROOT = Path(__file__).resolve().parents[2]


def _square(x):
    return x * x


def _fails(kind):
    if kind == "infeasible":
        raise InfeasibleError("flight D1 -> D2: no timing", failed=["curvature"])
    if kind == "input":
        raise InputError(("limits", "v_max"), "must be > 0")
    return kind


def _spin():
    while True:  # stops only through the carried time limit
        check_time("a long flight")
        time.sleep(0.01)


def _cap_seen():
    return memory_cap()


def _memory(nbytes):
    check_memory(nbytes, "a big flight")
    return nbytes


def _refaults(nbytes):
    """Minor page faults of a block of nbytes zeroed by malloc's caller (every page touched; not
    numpy's, which asks for huge pages), after one as large was freed."""
    import ctypes
    import resource

    ctypes.create_string_buffer(nbytes)  # touched, then freed
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    ctypes.create_string_buffer(nbytes)
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before


_REFAULTS = """
import sys
import tests.trajopt.test_workers as t
from trajopt.mission.workers import keep_freed_memory, run_all
if sys.argv[1] == "kept":
    print(int(keep_freed_memory()), t._refaults(int(sys.argv[2])))
elif sys.argv[1] == "workers":  # the pool's own workers: this process keeps its default
    print(1, min(run_all(t._refaults, [(int(sys.argv[2]),)] * 2, workers=2)))
else:
    print(1, t._refaults(int(sys.argv[2])))
"""


def _refaults_in_fresh_process(mode: str, nbytes: int) -> tuple[bool, int]:
    out = subprocess.run([sys.executable, "-c", _REFAULTS, mode, str(nbytes)], capture_output=True, text=True, cwd=ROOT,
                         check=True).stdout.split()
    return bool(int(out[0])), int(out[1])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt: Linux only")
def test_a_worker_keeps_freed_memory_for_the_next_flight():
    # 16 MB: above glibc's first mapping threshold, below the largest it accepts (32 MB); each
    # process a fresh one, so that none inherits this one's allocator
    nbytes = 16 * 2**20
    pages = nbytes // 4096
    set_here, kept = _refaults_in_fresh_process("kept", nbytes)
    if not set_here:
        pytest.skip("this libc takes no mallopt thresholds")
    _, default = _refaults_in_fresh_process("default", nbytes)
    if default < pages // 2:
        pytest.skip(f"the system's default already keeps the block ({default} page faults): nothing to tell apart")
    assert kept < pages // 20
    _, on_workers = _refaults_in_fresh_process("workers", nbytes)
    assert on_workers < pages // 20  # the pool's initializer did it in the workers


def test_results_come_back_in_the_jobs_order_whatever_the_cost_order():
    jobs = [(k,) for k in range(9)]
    assert run_all(_square, jobs, workers=2, cost=[k % 4 for k in range(9)]) == [k * k for k in range(9)]
    assert run_all(_square, jobs, workers=1) == [k * k for k in range(9)]


@pytest.mark.parametrize("kind, cls", [("infeasible", InfeasibleError), ("input", InputError)])
def test_an_error_in_a_worker_is_raised_in_the_caller_as_itself(kind, cls):
    with pytest.raises(cls) as info:
        run_all(_fails, [("fine",), (kind,), ("fine",)], workers=2)
    err = info.value
    assert type(err) is cls
    if cls is InfeasibleError:
        assert err.failed == ["curvature"] and "D1 -> D2" in str(err)
    else:
        here = InputError(("limits", "v_max"), "must be > 0")
        assert err.field == here.field and err.path == here.path and str(err) == str(here)


@pytest.mark.parametrize("thread", [True, False])
def test_loop_jobs_raise_the_first_failure_in_the_loops_order_and_run_nothing_after_it(thread):
    import threading

    seen = []

    def record(k):
        seen.append((k, threading.current_thread().name))
        return _fails(k)

    jobs = LoopJobs(record, thread=thread)
    # handed over out of the loop's order: "input" (key 3) before "infeasible" (key 2)
    for key, k in [(1, "a"), (3, "input"), (2, "infeasible"), (4, "b")]:
        jobs.submit((k,), key)
    with pytest.raises(InfeasibleError, match="D1 -> D2"):
        jobs.results()
    ran = [k for k, _ in seen]
    if thread:  # in the order handed over, on the thread of its own; nothing after the first failure
        assert ran == ["a", "input", "infeasible"]
        assert all(name.startswith("trajopt-flights") for _, name in seen)
    else:  # in the loop's order, stopping at its first failure
        assert ran == ["a", "infeasible"]
    fine = LoopJobs(_square, thread=thread)
    for k in range(5):
        fine.submit((k,), (-k,))
    assert fine.results() == [k * k for k in range(5)] and fine.span_s >= fine.wait_s >= 0


def test_loop_jobs_stop_waits_for_the_running_call():
    ended = []

    def slow(x):
        time.sleep(0.3)
        ended.append(x)

    jobs = LoopJobs(slow, thread=True)
    jobs.submit((1,), 1)
    jobs.submit((2,), 2)
    time.sleep(0.05)  # the first has started
    jobs.stop()
    assert ended == [1]  # the running call ended, the other was dropped
    time.sleep(0.35)
    assert ended == [1]


def test_on_one_cpu_the_missions_flights_fly_in_line(delivery_world, monkeypatch):
    # a second thread on one CPU only adds the lock's hand-overs
    import threading

    names = set()
    fly = mission_plan.fly

    def spy(*args):
        names.add(threading.current_thread().name)
        return fly(*args)

    monkeypatch.setattr(mission_plan, "fly", spy)
    monkeypatch.setattr(mission_plan, "FLIGHTS_ON_A_THREAD", True)
    monkeypatch.setattr(mission_plan, "resolve_workers", lambda w: 1 if w == "auto" else w)
    plan_mission(delivery_world, options=MissionOptions(route=("D1",)))
    assert names == {threading.main_thread().name}
    monkeypatch.setattr(mission_plan, "resolve_workers", lambda w: 2 if w == "auto" else w)
    names.clear()
    plan_mission(delivery_world, options=MissionOptions(route=("D1",)))
    assert len(names) == 1 and next(iter(names)).startswith("trajopt-flights")


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="fork: POSIX only")
def test_a_forked_child_makes_its_own_thread():
    # the parent's thread does not exist in a child forked after it ran: the child's calls must
    # not queue on the inherited executor (they would never run)
    import multiprocessing

    first = LoopJobs(_square, thread=True)
    first.submit((3,), 0)
    assert first.results() == [9]
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(1) as pool:
        assert pool.apply_async(_on_the_thread, (4,)).get(timeout=30) == 16


def _on_the_thread(x):
    jobs = LoopJobs(_square, thread=True)
    jobs.submit((x,), 0)
    return jobs.results()[0]


def test_waiting_for_the_thread_checks_the_time_limit_under_the_running_calls_stage():
    # a call stuck where it does not check (compiled code): the caller's wait names its stage
    def stuck():
        check_time("flight D1 -> D2")
        time.sleep(1.0)

    jobs = LoopJobs(stuck, thread=True)
    with pytest.raises(TimeLimitError) as info:
        with time_limit(0.3):
            jobs.submit((), 0)
            jobs.results()
    assert info.value.stage == "flight D1 -> D2" and info.value.limit_s == 0.3


def test_the_callers_time_limit_stops_a_worker():
    t0 = time.monotonic()
    with pytest.raises(TimeLimitError) as info:
        with time_limit(0.5):
            run_all(_spin, [(), ()], workers=2)
    assert info.value.stage == "a long flight" and info.value.limit_s == 0.5
    assert time.monotonic() - t0 < 10.0  # measured about 0.55 s


def test_the_callers_memory_cap_holds_in_a_worker():
    set_memory_cap(2**20)
    try:
        assert run_all(_cap_seen, [(), ()], workers=2) == [2**20, 2**20]
        with pytest.raises(InputError, match="memory cap"):
            run_all(_memory, [(10,), (2**21,)], workers=2)
    finally:
        set_memory_cap(None)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "many", 10**6])
def test_workers_must_be_a_count_or_auto(bad):
    with pytest.raises(InputError, match="workers"):
        resolve_workers(bad)


def test_auto_is_one_worker_per_usable_cpu():
    assert 1 <= resolve_workers("auto") <= 256
    assert resolve_workers(None) == 1 and resolve_workers(3) == 3


def test_a_new_pool_after_shutdown():
    assert run_all(_square, [(2,), (3,)], workers=2) == [4, 9]
    shutdown()
    assert run_all(_square, [(4,), (5,)], workers=2) == [16, 25]


@pytest.mark.slow
def test_the_mission_on_two_workers_is_the_mission_in_one_process(delivery_world):
    one = plan_mission(delivery_world)
    two = plan_mission(delivery_world, workers=2)
    assert two.workers == 2 and one.workers == 1
    assert np.array_equal(one.trajectory.coeffs, two.trajectory.coeffs)
    assert np.array_equal(one.trajectory.durations, two.trajectory.durations)
    assert one.report == two.report and one.arrivals == two.arrivals
    # the flights' wall time is what the flights took; in one process they fly on a thread
    # beside the search, on two workers the legs are searched and the flights flown there
    # (their named stages summed over the workers); the planning thread's own time (its stages,
    # the search's too in one process, and other) is within the wall time
    own = {m.workers: sum(v for k, v in m.stages.items() if k in ("inflate_s", "corridor_s", "mission_check_s"))
           for m in (one, two)}
    own[1] += one.stages["search_s"]
    for m in (one, two):
        assert 0 < m.stages["flights_s"] <= m.planning_time_s and m.stages["other_s"] >= -1e-9
        assert m.stages["search_s"] > 0
        assert own[m.workers] + m.stages["other_s"] <= m.planning_time_s + 1e-9


@pytest.mark.slow
def test_the_mission_with_its_flights_in_line_is_the_mission_with_them_on_a_thread(delivery_world, monkeypatch):
    # in one process the flights may fly on a thread beside the search (mission.plan.FLIGHTS_ON_A_THREAD);
    # in line after it (the default) they are the same, and the stages add up to the planning time
    monkeypatch.setattr(mission_plan, "resolve_workers", lambda w: 2 if w == "auto" else w)
    monkeypatch.setattr(mission_plan, "FLIGHTS_ON_A_THREAD", True)
    threaded = plan_mission(delivery_world)
    assert threaded.info["flights_on_a_thread"] is True
    monkeypatch.setattr(mission_plan, "FLIGHTS_ON_A_THREAD", False)
    in_line = plan_mission(delivery_world)
    assert in_line.info["flights_on_a_thread"] is False
    assert np.array_equal(threaded.trajectory.coeffs, in_line.trajectory.coeffs)
    assert np.array_equal(threaded.trajectory.durations, in_line.trajectory.durations)
    assert threaded.report == in_line.report and threaded.arrivals == in_line.arrivals
    stages = in_line.stages
    assert sum(v for k, v in stages.items() if k != "flights_s") == pytest.approx(in_line.planning_time_s, abs=1e-9)
    assert stages["flights_s"] <= in_line.planning_time_s


@pytest.mark.slow
def test_a_route_back_along_its_legs_is_the_same_on_two_workers(delivery_world):
    """Legs whose opposite was searched before (D2 -> D1 twice after D1 -> D2) take its path
    reversed, on the workers as in one process: every one of them is flown (none waits for
    ever), and the missions are the same."""
    from trajopt.mission import MissionOptions

    options = MissionOptions(route=("D1", "D2", "D1", "D3", "D2", "D1"))
    one = plan_mission(delivery_world, options=options)
    two = plan_mission(delivery_world, options=options, workers=2)
    assert np.array_equal(one.trajectory.coeffs, two.trajectory.coeffs) and one.report == two.report
    expanded = {leg.name: leg.nodes_expanded for leg in two.legs}
    assert [leg.nodes_expanded for leg in two.legs] == [leg.nodes_expanded for leg in one.legs]
    assert expanded["D1 -> D2"] > 0 and expanded["D2 -> D1"] == 0 and expanded["D3 -> D2"] > 0


@pytest.mark.slow
def test_a_route_back_and_forth_mirrors_a_mirror_on_two_workers(delivery_world):
    """D1 -> D2 -> D1 -> D2: the third flight mirrors the second, itself the first one's mirror
    (on the workers a mirror is made in the planning process, so the flight waiting on it is
    made there too); the missions are the same on one and two workers."""
    from trajopt.mission import MissionOptions

    options = MissionOptions(route=("D1", "D2", "D1", "D2"))
    one = plan_mission(delivery_world, options=options)
    two = plan_mission(delivery_world, options=options, workers=2)
    assert np.array_equal(one.trajectory.coeffs, two.trajectory.coeffs) and one.report == two.report
    city = [(f.name, t.info.get("mirror_of")) for f, t in zip(two.flights, two.flight_trajectories)][2:6]
    assert city == [("takeoff -> D1", None), ("D1 -> D2", None), ("D2 -> D1", "D1 -> D2"), ("D1 -> D2", "D2 -> D1")]


@pytest.mark.slow
def test_a_way_back_is_searched_where_the_way_outs_search_may_not_be_reversed(delivery_world):
    """The greedy search (exact=False) leaves no cells to reverse: the way back indoors is
    searched, on the workers once the way out is known not to reverse, as in one process."""
    planner = {"algorithm": "hybrid", "exact": False}
    one = plan_mission(delivery_world, planner=planner)
    two = plan_mission(delivery_world, planner=planner, workers=2)
    assert np.array_equal(one.trajectory.coeffs, two.trajectory.coeffs) and one.report == two.report
    for m in (one, two):
        back = {leg.name: leg for leg in m.legs}["indoor_goal -> start"]
        assert back.nodes_expanded > 0
        assert all("mirror_of" not in t.info for f, t in zip(m.flights, m.flight_trajectories)
                   if f.name == "transition -> start")


def test_on_workers_each_domains_legs_are_wrapped_in_order(delivery_world, monkeypatch):
    # the legs come back from the workers in any order; each domain's pieces are handed on from
    # its first leg, in order, each leg starting where the one before ended; the way back
    # indoors is the way out's piece reversed, made once that is wrapped
    import trajopt.mission.plan as plan

    calls = []
    wrap, mirrored = plan._wrap, plan._mirrored

    def recording(how, fn):
        def call(m, grids, kind, names, arg, out):
            calls.append((kind.value, tuple(names), how))
            return fn(m, grids, kind, names, arg, out)
        return call

    monkeypatch.setattr(plan, "_wrap", recording("searched", wrap))
    monkeypatch.setattr(plan, "_mirrored", recording("mirrored", mirrored))
    two = plan_mission(delivery_world, workers=2)
    outdoor = [c[1] for c in calls if c[0] == "outdoor"]
    assert [n for n, _ in outdoor] == ["takeoff", *two.route] and outdoor[-1][1] == "takeoff"
    assert [c[1:] for c in calls if c[0] == "indoor"] == [(("start", "indoor_goal"), "searched"),
                                                          (("indoor_goal", "start"), "mirrored")]
    legs = two.legs
    for a, b in zip(legs[:-1], legs[1:]):
        assert np.array_equal(a.path[-1], b.path[0])


def test_each_flight_is_handed_over_as_soon_as_its_legs_are_searched(delivery_world):
    # the indoor legs first (their flights are the longest), then each outdoor leg on its own:
    # a flight is handed over as soon as its legs are searched (in one process, run after the searches)
    from constraints import Limits
    from trajopt.mission import MissionOptions
    from trajopt.mission.plan import search_legs, validate

    m = validate(delivery_world, Limits(), MissionOptions(), None)
    calls = []
    pieces = search_legs(m, None, lambda k, p: calls.append((k, [leg.end for _, leg in p])))
    outdoor = [leg.end for _, leg in pieces[1]]
    assert calls == [(0, ["indoor_goal"]), (2, ["start"])] + [(1, outdoor[:n]) for n in range(1, len(outdoor) + 1)]
    assert len(outdoor) > 1
    # searched one by one, each leg still starts exactly where the one before ended, as one
    # search of the whole route joined them (the planner rounds a point to its grid's units)
    shifted = np.array([delivery_world.points[f"D{i}"] for i in (1, 2, 3)]) + [0.13, 0.37, 0.11]
    legs = search_legs(validate(delivery_world, Limits(), MissionOptions(), shifted), None)[1]
    assert all(np.array_equal(a[1].path[-1], b[1].path[0]) for a, b in zip(legs[:-1], legs[1:]))
    assert all(np.array_equal(c.waypoints[0], leg.path[0]) for c, leg in legs)


def test_the_command_on_workers_ends_with_its_workers(tmp_path):
    # the command ends its process without the interpreter's teardown (os._exit), which skips
    # atexit: its workers, waiting for their next call, outlived it and held the pipes they
    # inherited, so a caller reading its output waited for ever (this run timed out)
    cmd = [sys.executable, "-m", "trajopt.solve", str(ROOT / "examples" / "delivery.json"), "--workers", "2", "-o",
           str(tmp_path / "t.json")]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
                            start_new_session=True)
    try:
        _, err = proc.communicate(timeout=90)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # the command and the workers it left behind
        proc.communicate()
        pytest.fail("the command's output stayed open: its workers outlived it")
    assert proc.returncode == 0, err
    assert json.loads((tmp_path / "t.json").read_text())["status"] == "success"


def test_the_command_refuses_a_bad_worker_count(tmp_path):
    out = subprocess.run([sys.executable, "-m", "trajopt.solve", str(ROOT / "examples" / "delivery.json"), "--workers",
                          "0", "-o", str(tmp_path / "t.json")], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 2 and "--workers" in out.stderr and not (tmp_path / "t.json").exists()


def test_a_legs_search_error_on_the_workers_is_the_one_of_one_process(delivery_world):
    # a delivery point inside a building: the outdoor leg's search fails on a worker, and the
    # caller gets the same exception (class, message, the point it names) as in one process
    boxes = delivery_world.domain("outdoor").boxes
    inside = next(b for b in boxes if b[5] > 12.0)
    centre = [float((inside[0] + inside[3]) / 2) + 1.0, float((inside[1] + inside[4]) / 2) + 1.0, 11.0]
    errors = []
    for workers in (1, 2):
        with pytest.raises(Exception) as e:
            plan_mission(delivery_world, deliveries=[centre], workers=workers)
        errors.append(e.value)
    assert type(errors[0]) is type(errors[1]) and str(errors[0]) == str(errors[1])
    assert "inside an obstacle" in str(errors[1]) and "outdoor" in str(errors[1])


def _after(seconds, kind):
    time.sleep(seconds)
    return _fails(kind)


def test_the_scheduler_starts_the_most_urgent_ready_call_first():
    from trajopt.mission.workers import SPARE_CALLS, Scheduler

    sched = Scheduler(2)
    # calls hold both workers and the spare slots while the rest wait in the scheduler; one
    # worker stays held long after, so the waiting calls all run on the other, one after another,
    # in the order they are handed over (on two free workers their clocks would race)
    for k, pause in enumerate([0.3, 1.5] + [0.05] * SPARE_CALLS):
        sched.submit(("hold", k), _after, (pause, "fine"), priority=(0, k), order=(0, k))
    for k, urgency in enumerate((5, 1, 3, 2, 4)):
        sched.submit(("call", k), time.perf_counter, (), priority=(1, urgency), order=(1, k))
    done = []
    while (item := sched.next_done()) is not None:
        done.append(item)
    calls = sorted((t, tag[1]) for tag, t in done if tag[0] == "call")
    # each call returns the time it ran at: the ready ones ran by urgency, not as handed over
    assert [k for _, k in calls] == [1, 3, 2, 4, 0]
    assert sched.span_s >= 0.3 and 0 <= sched.wait_s <= sched.span_s


def test_the_scheduler_raises_the_first_failure_in_order_not_the_first_to_come():
    from trajopt.mission.workers import Scheduler

    sched = Scheduler(2)
    sched.submit("slow failure", _after, (0.3, "input"), priority=0, order=1)
    sched.submit("quick failure", _after, (0.0, "infeasible"), priority=0, order=2)
    sched.submit("fine", _after, (0.0, "fine"), priority=1, order=0)
    sched.submit("dropped", _after, (0.0, "fine"), priority=2, order=3)  # after a failure in order: its result dropped
    got = []
    with pytest.raises(InputError, match="v_max"):
        while (item := sched.next_done()) is not None:
            got.append(item[0])
    assert got == ["fine"]
    sched.submit("late", _after, (0.0, "fine"), priority=0, order=5)  # nothing after the failure is taken
    assert not sched.ready and not sched.running


_FLY, _FLY_MIRRORED, _SEARCH_LEG = mission_plan.fly, mission_plan.fly_mirrored, mission_plan.search_leg  # before any patch


def _fly_failing(m, pieces, dt_check, method):
    name = f"{pieces[0][1].start} -> {pieces[-1][1].end}"
    if name in ("takeoff -> D1", "transition -> start"):
        raise InfeasibleError(f"flight {name}: made to fail", failed=["curvature"])
    return _FLY(m, pieces, dt_check, method)


def _fly_mirrored_failing(m, pieces, original, dt_check, method):
    # the way back indoors: the way out's flight reversed (its own optimisation only where that fails)
    name = f"{pieces[0][1].start} -> {pieces[-1][1].end}"
    if name == "transition -> start":
        raise InfeasibleError(f"flight {name}: made to fail", failed=["curvature"])
    return _FLY_MIRRORED(m, pieces, original, dt_check, method)


def _fly_failing_with_the_column(m, pieces, dt_check, method):
    # the first flight and the ascent column's: the column is handed over first (before any
    # search), the first flight comes first in the loop's order
    name = f"{pieces[0][1].start} -> {pieces[-1][1].end}"
    if name in ("start -> transition", "transition -> takeoff"):
        raise InfeasibleError(f"flight {name}: made to fail", failed=["curvature"])
    return _FLY(m, pieces, dt_check, method)


def _search_failing_slowly(grid, pts, limits, planner, names, domain):
    if list(names) == ["start", "indoor_goal"]:
        time.sleep(0.5)  # the outdoor legs come back first
        raise InfeasibleError("start -> indoor_goal: made to fail", failed=["search"])
    return _SEARCH_LEG(grid, pts, limits, planner, names, domain)


def _wrap_failing(m, grids, kind, names, route, out):
    if kind.value == "outdoor":
        raise InputError("path", "an outdoor corridor made to fail")
    return mission_plan.__dict__["_WRAP"](m, grids, kind, names, route, out)


@pytest.mark.parametrize("case", ["two flights fail", "the first flight and a column's fail",
                                  "a slow search fails before a corridor does"])
def test_the_error_on_workers_is_the_one_of_one_process(delivery_world, monkeypatch, case):
    # which of several failures is raised does not depend on the number of workers, nor on
    # the flights flying on a thread in one process or in line: the first in the order of the
    # loop (searches in their order, each leg's corridor after it, each flight after its last
    # leg's search, the columns' after the first, in the order of the chain)
    shutdown()  # the workers are forked with the patches below
    if case == "two flights fail":
        monkeypatch.setattr(mission_plan, "fly", _fly_failing)
        monkeypatch.setattr(mission_plan, "fly_mirrored", _fly_mirrored_failing)
    elif case == "the first flight and a column's fail":
        monkeypatch.setattr(mission_plan, "fly", _fly_failing_with_the_column)
    else:
        monkeypatch.setattr(mission_plan, "search_leg", _search_failing_slowly)
        monkeypatch.setitem(mission_plan.__dict__, "_WRAP", mission_plan._wrap)
        monkeypatch.setattr(mission_plan, "_wrap", _wrap_failing)
    errors = []
    try:
        for workers, thread in ((1, True), (1, False), (2, False)):
            monkeypatch.setattr(mission_plan, "FLIGHTS_ON_A_THREAD", thread)
            monkeypatch.setattr(mission_plan, "resolve_workers", lambda w: 2 if w == "auto" else w)
            with pytest.raises(Exception) as e:
                plan_mission(delivery_world, workers=workers)
            errors.append(e.value)
    finally:
        shutdown()
    for other in errors[1:]:
        assert type(errors[0]) is type(other) and str(errors[0]) == str(other), errors
    if case == "two flights fail":
        # the way back indoors, handed over with the way out's leg (its mirror): before the city's in the loop
        assert "transition -> start" in str(errors[0])
    elif case == "the first flight and a column's fail":
        assert "start -> transition" in str(errors[0])
    else:
        assert "start -> indoor_goal" in str(errors[0])
