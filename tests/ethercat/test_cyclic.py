"""Pacing and statistics with a fake clock (no real time involved)."""
from cranecat.ethercat.cyclic import CycleStats, Ticker, percentile


class FakeTime:
    def __init__(self):
        self.now = 0.0
        self.sleeps = []

    def clock(self):
        return self.now

    def sleep(self, s):
        self.sleeps.append(s)
        self.now += s


def test_ticker_keeps_absolute_deadlines():
    t = FakeTime()
    tick = Ticker(0.001, clock=t.clock, sleep=t.sleep)
    starts = []
    for work in [0.0002, 0.0007, 0.0001, 0.0]:
        tick.wait()
        starts.append(round(t.now, 9))
        t.now += work
    assert starts == [0.0, 0.001, 0.002, 0.003]
    assert tick.overruns == 0


def test_ticker_counts_overrun_and_restarts_schedule():
    t = FakeTime()
    tick = Ticker(0.001, clock=t.clock, sleep=t.sleep)
    tick.wait()
    t.now += 0.0035  # a cycle took 3.5 periods
    tick.wait()
    assert tick.overruns == 1
    start = t.now
    tick.wait()
    assert round(t.now - start, 9) == 0.001


def test_stats_counts_wkc_errors_and_lost_frames():
    s = CycleStats()
    for wkc in [6, 6, 3, -1, 6]:
        s.record(wkc, 6, 0.0002)
    summary = s.summary()
    assert summary.cycles == 5 and summary.wkc_errors == 2 and summary.lost_frames == 1
    assert round(summary.p50_us) == 200


def test_percentile_interpolates():
    assert percentile([1, 2, 3, 4], 50) == 2.5
    assert percentile([5], 99) == 5


def test_histogram_bins():
    s = CycleStats()
    for us in [40, 150, 150, 6000]:
        s.record(6, 6, us * 1e-6)
    hist = dict(s.histogram())
    assert hist["< 50"] == 1 and hist["100-200"] == 2 and hist[">= 5000"] == 1


def test_steady_gc_freezes_the_setup_for_the_loop_and_releases_it_after():
    import gc

    from cranecat.realtime import steady_gc

    setup = [[i] for i in range(1000)]            # tracked objects made before the loop
    assert gc.get_freeze_count() == 0
    with steady_gc():
        frozen = gc.get_freeze_count()
        assert frozen >= len(setup)               # a full collection no longer walks them
        loop_garbage = [[k] for k in range(10)]
        assert gc.get_freeze_count() == frozen    # what the loop makes stays collectable
    assert gc.get_freeze_count() == 0 and loop_garbage
