"""Keeps `make test-quick`'s promise: the tests not marked slow run in under two minutes with
numba's cache filled.  Each of them may take QUICK_LIMIT seconds at most and all of them
QUICK_BUDGET seconds together, numba's compiling in the test's own process aside (an empty cache
compiles in any test; the cache keeps what it compiles for the next run); a run given
--quick-promise (`make test`, `make test-quick`) fails otherwise, naming each test to mark slow.
A test's time includes the set-up of the fixtures it is the first to take; a fixture wider than
a function that a slow test set up first is charged, once, to the first test not marked slow that
takes it, as `make test-quick` (which runs no slow test) would charge it."""
import time

import pytest

QUICK_LIMIT = 3.0
QUICK_BUDGET = 90.0


class _Compiling:
    """The wall-time spans (time.time()) of numba's outermost compilations in this process."""

    def __init__(self):
        self.depth, self.begun, self.spans = 0, 0.0, []

    def start(self):
        if self.depth == 0:
            self.begun = time.time()
        self.depth += 1

    def end(self):
        self.depth -= 1
        if self.depth == 0:
            self.spans.append((self.begun, time.time()))

    def within(self, t0, t1):
        return sum(max(0.0, min(b, t1) - max(a, t0)) for a, b in self.spans)


COMPILING = _Compiling()


def _listen(event_module, kind):
    class Listener(event_module.Listener):
        def on_start(self, event):
            COMPILING.start()

        def on_end(self, event):
            COMPILING.end()
    event_module.register(kind, Listener())


def pytest_addoption(parser):
    parser.addoption("--quick-promise", action="store_true",
                     help="fail when a test not marked slow takes over --quick-limit seconds, or all of them "
                          "over --quick-budget, numba's compiling aside")
    parser.addoption("--quick-limit", type=float, default=QUICK_LIMIT, help=f"default {QUICK_LIMIT:g}")
    parser.addoption("--quick-budget", type=float, default=QUICK_BUDGET, help=f"default {QUICK_BUDGET:g}")


def pytest_configure(config):
    if not config.getoption("--quick-promise"):
        return
    from numba.core import event
    _listen(event, "numba:compile")
    try:
        from numba.cuda.core import event as cuda_event
        _listen(cuda_event, "numba-cuda:compile")
    except ImportError:      # numba-cuda not installed
        pass
    config.pluginmanager.register(Measure())
    if not hasattr(config, "workerinput"):     # the process that reports (xdist's controller)
        config.pluginmanager.register(Promise(config.getoption("--quick-limit"),
                                              config.getoption("--quick-budget")))


class Measure:
    """Each phase's report carries the seconds numba spent compiling in it (to the controller too)
    and, at set-up, the fixtures wider than a function that the test takes and a slow test set
    up: [(name and where it is defined, seconds it took, compiling aside)]."""

    def __init__(self):
        self.slow_item = False
        self.by_slow = {}       # (fixture, where) -> seconds of its set-up, for those a slow test made

    def pytest_runtest_setup(self, item):
        self.slow_item = item.get_closest_marker("slow") is not None

    @pytest.hookimpl(hookwrapper=True)
    def pytest_fixture_setup(self, fixturedef, request):
        t0 = time.time()
        yield
        t1 = time.time()
        if fixturedef.scope != "function" and self.slow_item:
            self.by_slow[fixturedef.argname, fixturedef.baseid] = max(0.0, t1 - t0 - COMPILING.within(t0, t1))

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_makereport(self, item, call):
        outcome = yield
        report = outcome.get_result()
        report.user_properties.append(("compiling_s", COMPILING.within(call.start, call.stop)))
        if call.when == "setup":
            defs = item._fixtureinfo.name2fixturedefs.values()
            used = {(d.argname, d.baseid) for chain in defs for d in chain}
            report.user_properties.append(
                ("slow_fixtures", [[f"{k[0]}@{k[1]}", t] for k, t in self.by_slow.items() if k in used]))


class Promise:
    def __init__(self, limit, budget):
        self.limit, self.budget = limit, budget
        self.times = {}     # nodeid -> seconds, compiling aside, of the tests not marked slow
        self.charged = set()    # the slow tests' fixtures charged to a test not marked slow

    def pytest_runtest_logreport(self, report):
        if "slow" in report.keywords:
            return
        props = report.user_properties
        compiling = sum(v for k, v in props if k == "compiling_s")
        t = max(0.0, report.duration - compiling)
        for name, seconds in (f for k, v in props if k == "slow_fixtures" for f in v):
            if name not in self.charged:
                self.charged.add(name)
                t += seconds
        self.times[report.nodeid] = self.times.get(report.nodeid, 0.0) + t

    def broken(self):
        over = sorted(((t, n) for n, t in self.times.items() if t > self.limit), reverse=True)
        return over, sum(self.times.values())

    def pytest_terminal_summary(self, terminalreporter):
        over, total = self.broken()
        tr = terminalreporter
        tr.write_sep("-", f"make test-quick: {len(self.times)} tests not marked slow, {total:.0f} s "
                          f"compiling aside (budget {self.budget:g} s)")
        for t, n in over:
            tr.write_line(f"{t:6.1f} s  {n}: over {self.limit:g} s, mark it slow")
        if total > self.budget:
            tr.write_line(f"the tests not marked slow take {total:.0f} s together, over {self.budget:g} s: "
                          "mark the slowest slow")

    @pytest.hookimpl(tryfirst=True)
    def pytest_sessionfinish(self, session):
        over, total = self.broken()
        if (over or total > self.budget) and session.exitstatus == 0:
            session.exitstatus = 1
