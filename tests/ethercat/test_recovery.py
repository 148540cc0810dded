"""SlaveSupervisor decisions against a scripted pysoem-like master (no network needed)."""
from cranecat.ethercat.recovery import SlaveSupervisor
from cranecat.ethercat.states import AlState

SAFEOP_ERR = AlState.SAFEOP | 0x10


class FakeSlave:
    def __init__(self, name, state=AlState.OP):
        self.name = name
        self.state = state
        self.al_status = 0
        self.is_lost = False
        self.written = []  # states requested through write_state
        self.reconfig_result = AlState.SAFEOP
        self.recover_result = 0
        self.reconfigs = 0
        self.recovers = 0
        self.next_read = None  # state the next read_state reports

    def write_state(self):
        self.written.append(self.state)

    def reconfig(self, timeout):
        self.reconfigs += 1
        return self.reconfig_result

    def recover(self, timeout):
        self.recovers += 1
        return self.recover_result


class FakeMaster:
    def __init__(self, *slaves):
        self.slaves = list(slaves)
        self.reads = 0

    def read_state(self):
        self.reads += 1
        for s in self.slaves:
            if s.next_read is not None:
                s.state = s.next_read


def supervisor(master):
    clock = iter(range(1000))  # each check is one "second" later: retries always allowed
    return SlaveSupervisor(master, [s.name for s in master.slaves], retry_interval_s=0.5,
                           clock=lambda: next(clock))


def test_all_op_does_nothing():
    m = FakeMaster(FakeSlave("A"), FakeSlave("B"))
    sup = supervisor(m)
    assert sup.check() == []
    assert sup.down == set()
    assert m.slaves[0].written == [] and m.slaves[1].written == []


def test_safeop_error_is_acknowledged_then_op_requested():
    b = FakeSlave("B", SAFEOP_ERR)
    b.al_status = 0x001B
    m = FakeMaster(FakeSlave("A"), b)
    sup = supervisor(m)
    events = sup.check()
    assert [e.what for e in events] == ["dropped", "ack-error"]
    assert "0x001B (Sync manager watchdog)" in events[0].detail
    assert b.written == [AlState.SAFEOP | 0x10]
    assert sup.down == {1}
    b.next_read = AlState.SAFEOP
    assert [e.what for e in sup.check()] == ["request-op"]
    assert b.written[-1] == AlState.OP
    b.next_read = AlState.OP
    assert [e.what for e in sup.check()] == ["op"]
    assert sup.down == set()


def test_lost_slave_is_recovered_reconfigured_and_back_in_op():
    b = FakeSlave("B", AlState.NONE)
    m = FakeMaster(FakeSlave("A"), b)
    sup = supervisor(m)
    events = sup.check()
    assert [e.what for e in events] == ["dropped", "lost"]
    assert b.is_lost and sup.lost == {1} and b.recovers == 1
    # Comes back power-cycled: recover() re-assigns its address, then INIT -> reconfig.
    b.recover_result = 1
    assert [e.what for e in sup.check()] == ["recovered"]
    assert not b.is_lost and sup.lost == set()
    b.next_read = AlState.INIT
    assert [e.what for e in sup.check()] == ["reconfigured"]
    assert b.reconfigs == 1
    b.next_read = AlState.SAFEOP
    assert [e.what for e in sup.check()] == ["request-op"]
    b.next_read = AlState.OP
    assert [e.what for e in sup.check()] == ["op"]
    assert sup.down == set() and sup.lost == set()


def test_lost_slave_returning_with_its_state_is_found():
    b = FakeSlave("B", AlState.NONE)
    m = FakeMaster(FakeSlave("A"), b)
    sup = supervisor(m)
    sup.check()
    b.next_read = SAFEOP_ERR  # kept its address, watchdog expired meanwhile
    assert [e.what for e in sup.check()] == ["ack-error", "found"]
    assert sup.lost == set() and sup.down == {1}


def test_retries_are_rate_limited():
    b = FakeSlave("B", AlState.NONE)
    m = FakeMaster(FakeSlave("A"), b)
    t = [0.0]
    sup = SlaveSupervisor(m, ["A", "B"], retry_interval_s=0.02, clock=lambda: t[0])
    sup.check()
    sup.check()
    sup.check()
    assert b.recovers == 1
    t[0] = 0.021
    sup.check()
    assert b.recovers == 2


def test_init_slave_is_found_at_its_position_before_reconfig():
    # A broadcast state read says INIT for a slave that restarted without its station address:
    # recover() (position check / re-addressing) comes first, then reconfig().
    b = FakeSlave("B", AlState.INIT)
    b.recover_result = 1
    m = FakeMaster(FakeSlave("A"), b)
    sup = supervisor(m)
    assert [e.what for e in sup.check()] == ["dropped", "reconfigured"]
    assert (b.recovers, b.reconfigs) == (1, 1)


def test_init_slave_that_is_not_at_its_position_is_lost_not_reconfigured():
    b = FakeSlave("B", AlState.INIT)
    b.recover_result = 0
    m = FakeMaster(FakeSlave("A"), b)
    sup = supervisor(m)
    assert [e.what for e in sup.check()] == ["dropped", "not-found", "lost"]
    assert b.reconfigs == 0 and sup.lost == {1}


def test_implausible_state_is_reported_and_not_acted_on():
    b = FakeSlave("B", 0x0B | 0x10)       # no AL state: a reply that belonged to another request
    m = FakeMaster(FakeSlave("A"), b)
    sup = supervisor(m)
    assert [e.what for e in sup.check()] == ["implausible"]
    assert b.written == [] and b.reconfigs == 0 and b.recovers == 0 and sup.down == {1}
    b.next_read = AlState.OP
    assert [e.what for e in sup.check()] == ["op"]


def test_silent_segment_gets_no_writes_and_counts_from_the_third_lost_frame():
    a, b = FakeSlave("A"), FakeSlave("B")
    m = FakeMaster(a, b)
    sup = supervisor(m)
    assert sup.segment_silent() == [] and sup.segment_silent() == [] and sup.down == set()  # late frames
    sup.frame_returned()
    assert not sup.silent
    assert sup.segment_silent() == [] and sup.segment_silent() == []
    assert [e.what for e in sup.segment_silent()] == ["silent"]
    assert sup.down == {0, 1} and sup.declared_silent
    assert sup.segment_silent() == [] and m.reads == 0          # nothing read or written meanwhile
    sup.frame_returned()
    assert sup.silent                                           # until the states are read
    assert [e.what for e in sup.check()] == ["answers", "op", "op"]
    assert not sup.silent and sup.down == set()


def test_recovery_work_per_check_stops_at_the_budget():
    t = [0.0]

    def clock():
        t[0] += 0.004                   # every action costs 4 ms
        return t[0]

    slaves = [FakeSlave(n, AlState.SAFEOP) for n in "ABC"]
    m = FakeMaster(*slaves)
    sup = SlaveSupervisor(m, ["A", "B", "C"], retry_interval_s=0.0, clock=clock, budget_s=0.005)
    whats = [e.what for e in sup.check()]
    assert whats.count("request-op") == 2      # the first always runs; the second starts within budget
    assert whats.count("dropped") == 3
