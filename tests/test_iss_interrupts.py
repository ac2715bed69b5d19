"""Interrupts and devices of the instruction-set simulator (docs/iss.md "Interrupts and devices").

A small firmware, assembled by the project: the reset vector goes to an init that programs
timer 0 for 200 Hz (firmware_model.timer's period), starts free-running timer 1, enables TINT0
and INT0, and idles in a background loop.  The TINT0 ISR reads the two ADC codes and writes
them, a sample counter and timer 1's count to the host link; the INT0 (photo switch) ISR reads
timer 1's count into memory.  Every expected value is worked out here from the rules: the
cycle of each word (docs/iss.md "Cycles": code in STRB0 with no wait states, 1 cycle a fetch;
IOSTRB with 1 wait state: a read 2, a write 3), the entry cost, and timer 1 counting every 2
cycles from the cycle it is started.  The photo-switch latches are held against
firmware_model.timer.capture_pulses for the same pulse times and latency, and against a closed
form in exact fractions.
"""

import textwrap
from fractions import Fraction

import numpy as np
import pytest

from firmware_model.asm import assemble
from firmware_model.iss import Machine, SimulationError, core, interrupts
from firmware_model.iss.interrupts import ENTRY_CYCLES, pulse_edges
from firmware_model.timer import capture_pulses, timer0_setup

from iss_helpers import M32, RAM0, RAM1, TEXT

CLOCK, RATE = 60, 200.0
SETUP = timer0_setup(RATE, CLOCK)
P = SETUP.period                      # 75,000 ticks = 150,000 cycles a sample
F_H1 = SETUP.f_h1
STACK = RAM1 + 0x80
N = 12                                # sample periods run
BASES = {".text": TEXT, ".data": RAM0, "vectors": 0x000000}

FIRMWARE = f"""
        .sect "vectors"
        .word start             ; 0 reset
        .word photo_isr         ; 1 INT0
        .word 0, 0, 0, 0, 0, 0, 0
        .word sample_isr        ; 9 TINT0

        .data
stack   .word {STACK}
t1      .word 0x808030          ; timer 1 global control (counter +4, period +8)
t0      .word 0x808020
adc     .word 0x810000          ; adc_y1, adc_y2 = +1
host    .word 0x810010
latchp  .word latches
period  .word {P}
free    .word 0xFFFFFFFF
ie      .word 0x101             ; TINT0 | INT0
go      .word 0x2C0             ; CLKSRC | HLD_ | GO, pulse mode
count   .word 0
busy    .word 0
latches .space 64

        .text
start   LDI   0x87, DP          ; the .data page
        LDI   @stack, SP
        LDI   @t1, AR0
        LDI   @t0, AR1
        LDI   @adc, AR2
        LDI   @host, AR3
        LDI   @latchp, AR7
        LDI   @period, R0
        STI   R0, *+AR1(8)
        LDI   @free, R0
        STI   R0, *+AR0(8)
        LDI   @ie, R0
        LDI   R0, IE
        LDI   @go, R0
        STI   R0, *AR0          ; timer 1 starts: the photo switch's time origin
        STI   R0, *AR1          ; timer 0 starts one cycle later
loop    IDLE                    ; sets GIE and waits
        BR    loop

sample_isr
        PUSH  ST                ; 1
        PUSH  R0                ; 1
        LDI   1, R0             ; 1
        STI   R0, @busy         ; 1
        LDI   *AR2, R0          ; 2 (IOSTRB read) + ... = max(fetch 1 + read 2) = 3
        STI   R0, *AR3          ; fetch 1 + write 3 = 4
        LDI   *+AR2(1), R0      ; 3
        STI   R0, *AR3          ; 4
        LDI   @count, R0        ; 1
        ADDI  1, R0             ; 1
        STI   R0, @count        ; 1
        STI   R0, *AR3          ; 4
        LDI   *+AR0(4), R0      ; timer 1's count: peripheral bus, 1
        STI   R0, *AR3          ; 4
        LDI   0, R0             ; 1
        STI   R0, @busy         ; 1
        POP   R0                ; 1
        POP   ST                ; 1
        RETI                    ; 4
sample_end

photo_isr
        PUSH  ST                ; 1
        PUSH  R0                ; 1
        LDI   *+AR0(4), R0      ; the latch: timer 1's count
        STI   R0, *AR7++
        LDI   @busy, R0         ; did it interrupt the sample ISR?
        STI   R0, *AR7++
        POP   R0
        POP   ST
        RETI
photo_end
"""
SAMPLE_ISR_CYCLES = 1 + 1 + 1 + 1 + 3 + 4 + 3 + 4 + 1 + 1 + 1 + 4 + 1 + 4 + 1 + 1 + 1 + 1 + 4
T1_READ_AT = 1 + 1 + 1 + 1 + 3 + 4 + 3 + 4 + 1 + 1 + 1 + 4     # cycles before the timer-1 read
LATENCY = ENTRY_CYCLES + 2            # request to the photo ISR's timer-1 read (two PUSHes)
T0_AFTER_T1 = 1                       # timer 0 is started by the word after timer 1's


def _machine(codes, times, source=FIRMWARE, **kw):
    prog = assemble(source, BASES)
    m = Machine(**kw)
    m.load(prog.image())
    m.reset()                             # PC from the reset vector
    assert m.pc == prog.symbols["start"]
    m.devices(adc=codes, pulses=pulse_edges(times, f_h1=F_H1))
    return m, prog


def _codes(n, seed=1):
    return np.random.default_rng(seed).integers(-2048, 2048, size=(n, 2))


def _pulses():
    """One pulse in most sample intervals, 20-80 % into it (the CPU idles then), on the
    recording format's 1 ns grid."""
    rng = np.random.default_rng(7)
    k = np.array([1, 2, 3, 5, 6, 8, 9, 10])
    return np.round((k + rng.uniform(0.2, 0.8, k.size)) / RATE, 9)


def _latches(m, prog, count):
    at = prog.symbols["latches"]
    words = [m.read(at + i) for i in range(2 * count)]
    return np.array(words[0::2]), np.array(words[1::2])


def _run_periods(m):
    # timer 0's N-th TINT0 comes at its start + 2 P N; stop half a period after it
    return m.run(10**6, until=2 * P * N + P)


@pytest.fixture(scope="module")
def ran():
    codes, times = _codes(N + 4), _pulses()
    m, prog = _machine(codes, times)
    result = _run_periods(m)
    return m, prog, codes, times, result


def test_the_sample_isr_runs_once_a_timer_period(ran):
    m, _, _, times, result = ran
    assert result.status == "cycle limit"
    assert m.interrupts() == {"TINT0": N, "INT0": len(times)} and m.missed_events == 0
    words = m.host_link().reshape(-1, 4)
    assert list(words[:, 2]) == list(range(1, N + 1))             # the sample counter
    # timer 1 read at the j-th TINT0 (cycle T0_AFTER_T1 + 2 P j from timer 1's start), after
    # the entry and the words before the read: exactly P ticks a period, never twice, never skipped
    j = np.arange(1, N + 1)
    assert list(words[:, 3]) == list((T0_AFTER_T1 + 2 * P * j + ENTRY_CYCLES + T1_READ_AT) // 2)


def test_host_link_carries_the_adc_codes_in_order(ran):
    m, _, codes, _, _ = ran
    words = m.host_link().reshape(-1, 4)
    assert list(words[:, 0]) == [int(c) & M32 for c in codes[:N, 0]]
    assert list(words[:, 1]) == [int(c) & M32 for c in codes[:N, 1]]
    assert m.host_dropped == 0


def test_photo_switch_latches_equal_the_firmware_models(ran):
    m, prog, _, times, _ = ran
    latch, busy = _latches(m, prog, len(times))
    assert not busy.any()                                         # never inside the sample ISR
    cap = capture_pulses(times, t0=0.0, n=N + 1, setup=SETUP, fs=RATE, latency_cycles=LATENCY)
    rows = np.flatnonzero(cap.pulse)
    assert rows.size == len(times) and cap.overwritten == 0
    model = (rows * P - cap.ticks[rows]) % 2**32
    assert list(latch) == list(model)
    # closed form: floor((t f(H1) + latency) / 2), exact
    exact = [(Fraction(round(t * 10**9), 10**9) * int(F_H1) + LATENCY) // 2 for t in times]
    assert list(latch) == exact


def test_cycles_per_isr_invocation_from_the_profile(ran):
    m, prog, _, times, _ = ran
    s = prog.symbols
    assert m.cycles_in(s["sample_isr"], s["sample_end"] - 1) == N * SAMPLE_ISR_CYCLES
    per_call = m.cycles_in(s["sample_isr"], s["sample_end"] - 1) / N + m.interrupt_entry
    assert per_call == SAMPLE_ISR_CYCLES + ENTRY_CYCLES
    photo = m.cycles_in(s["photo_isr"], s["photo_end"] - 1)
    assert photo == len(times) * (1 + 1 + 1 + 1 + 1 + 1 + 1 + 1 + 4)
    # the rest of the time the CPU idles: the count reached the limit
    assert m.cycles == 2 * P * N + P and m.idle_cycles > 0.99 * m.cycles


def test_a_pulse_during_the_sample_isr_waits_for_its_reti():
    codes = _codes(4)
    # 20 cycles after the first TINT0: inside the sample ISR (busy set), which runs with GIE
    # clear
    edge = T0_AFTER_T1 + 2 * P + 20
    times = np.array([np.ceil(edge / F_H1 * 1e9) / 1e9])
    m, prog = _machine(codes, times)
    m.run(10**5, until=3 * P)
    latch, busy = _latches(m, prog, 1)
    assert not busy.any()
    reti_done = T0_AFTER_T1 + 2 * P + ENTRY_CYCLES + SAMPLE_ISR_CYCLES
    assert latch[0] == (reti_done + LATENCY) // 2                  # taken after RETI
    assert latch[0] > (edge + LATENCY) // 2


DELAYED = textwrap.dedent("""
        .sect "vectors"
        .word 0
        .word isr
        .text
    start   LDI   1, IE
            OR    2000h, ST
            BRD   target
            LDI   1, IF         ; slot 1: INT0 requested
            ADDI  1, R1         ; slot 2
            ADDI  1, R2         ; slot 3
            ADDI  100, R3       ; skipped by the branch
    target  ADDI  1, R4
            BR    target
    isr     LDI   R1, R5        ; what the slots had done at entry
            LDI   R2, R6
            LDI   R4, R7
            POP   AR0           ; the return address
            IDLE
    """)


def _delayed(**kw):
    prog = assemble(DELAYED, BASES)
    m = Machine(**kw)
    m.load(prog.image(), entry=prog.symbols["start"])
    m["SP"] = STACK
    return m, prog, m.run(100)


def test_entry_waits_for_a_delayed_branchs_slots_and_pushes_its_target():
    m, prog, result = _delayed()
    assert result.status == "idle"
    assert (m["R5"], m["R6"], m["R7"], m["R3"]) == (1, 1, 0, 0)
    assert m["AR0"] == prog.symbols["target"]
    assert m.interrupts() == {"INT0": 1}


def _timer0(period, body):
    """A program that sets timer 0's period, enables TINT0 and goes on with ``body``; its ISR
    at label isr is vector 9's."""
    return textwrap.dedent("""
        .sect "vectors"
        .word 0
        .word 0, 0, 0, 0, 0, 0, 0, 0
        .word isr               ; 9 TINT0
        .data
    t0      .word 0x808020
        .text
    start   LDI   0x87, DP
            LDI   @t0, AR1
            LDI   {period}, R0
            STI   R0, *+AR1(8)
            LDI   100h, IE
    """).format(period=period) + textwrap.dedent(body)


def test_an_rpts_repeat_is_not_interrupted():
    # period 10 ticks: TINT0 20 cycles after the start
    prog = assemble(_timer0(10, """
            OR    2000h, ST
            LDI   2C0h, R0
            STI   R0, *AR1
            RPTS  99
            ADDI  1, R5
            ADDI  1, R6
    isr     LDI   R5, R7        ; the repeat's progress at entry
            LDI   0, IE
            IDLE
    """), BASES)
    m = Machine()
    m.load(prog.image(), entry=TEXT)
    m["SP"] = STACK
    assert m.run(1000).status == "idle"
    assert m["R7"] == 100 and m["R6"] == 0        # the whole repeat, then the entry
    assert m.read(STACK + 1) == prog.symbols["isr"] - 1          # pushed: the word after it


def test_idle_with_nothing_enabled_stops_and_gie_is_set():
    prog = assemble("start LDI 5, R0\n    IDLE\n    LDI 6, R0\n", BASES)
    m = Machine()
    m.load(prog.image(), entry=TEXT)
    assert m.run(100).status == "idle" and m["ST"] & 0x2000 and m["R0"] == 5


def test_reading_past_the_adc_codes_is_an_error():
    m, _ = _machine(_codes(2), [])
    with pytest.raises(SimulationError, match="past the last of its 2 codes"):
        m.run(10**5, until=10 * P)


# ---- planted faults --------------------------------------------------------------------------

def test_planted_fault_gie_left_set_at_entry_is_caught(monkeypatch):
    real = interrupts.service

    def leaves_gie(regs, mem, mpages, ctl, npc, blocked):
        pc, stop = real(regs, mem, mpages, ctl, npc, blocked)
        if pc != npc:
            regs[21] |= 0x2000
        return pc, stop

    monkeypatch.setattr(core, "service", leaves_gie)
    codes = _codes(4)
    edge = T0_AFTER_T1 + 2 * P + 20
    m, prog = _machine(codes, [np.ceil(edge / F_H1 * 1e9) / 1e9], loop=core.run_table.py_func)
    m.run(10**5, until=3 * P)
    _, busy = _latches(m, prog, 1)
    assert busy.all()                      # the photo ISR nested inside the sample ISR


def test_planted_fault_timer_period_off_by_one_is_caught():
    wrong = FIRMWARE.replace(f"period  .word {P}", f"period  .word {P + 1}")
    m, _ = _machine(_codes(N + 4), [], wrong)
    _run_periods(m)
    words = m.host_link().reshape(-1, 4)
    j = np.arange(1, len(words) + 1)
    assert list(words[:, 3]) != list((T0_AFTER_T1 + 2 * P * j + ENTRY_CYCLES + T1_READ_AT) // 2)


def test_planted_fault_entry_inside_delay_slots_is_caught(monkeypatch):
    real = interrupts.service
    monkeypatch.setattr(core, "service", lambda regs, mem, mpages, ctl, npc, blocked:
                        real(regs, mem, mpages, ctl, npc, False))
    m, _, _ = _delayed(loop=core.run_table.py_func)
    assert (m["R5"], m["R6"]) != (1, 1)            # taken in the middle of the slots


def test_timer_registers_read_back_and_hold():
    prog = assemble(textwrap.dedent("""
        .data
    t0      .word 0x808020
        .text
    start   LDI   0x87, DP
            LDI   @t0, AR1
            LDI   7, R0
            STI   R0, *+AR1(8)      ; period 7
            LDI   2C0h, R0
            STI   R0, *AR1          ; GO: counting from this word's cycle
            RPTS  39
            NOP
            LDI   *+AR1(4), R1      ; counter
            LDI   *AR1, R2          ; control: GO reads 0
            LDI   200h, R0
            STI   R0, *AR1          ; HLD_ = 0: hold
            RPTS  19
            NOP
            LDI   *+AR1(4), R3      ; held
            LDI   *+AR1(8), R4      ; period
            IACK  *AR1              ; a dummy read of the control register: 1 cycle
            IDLE
    """), BASES)
    m = Machine()
    m.load(prog.image(), entry=TEXT)
    m.run(1000)
    s = prog.symbols["start"]
    go = m.profile()
    start = sum(go[a] for a in range(s, s + 5))           # cycles before the GO word
    read = start + 1 + 4 + 40                             # the counter read's cycle
    assert m["R1"] == ((read - start) // 2) % 7 and m["R2"] == 0x280
    hold = read + 1 + 1 + 1                               # the HLD_ = 0 write's cycle
    assert m["R3"] == ((hold - start) // 2) % 7 and m["R4"] == 7
    assert go[s + 16] == 1 and m.timer_count(0) == m["R3"]


TIMER_ONLY = """
            LDI   {ctrl}, R0
            STI   R0, *AR1
    loop    IDLE
            BR    loop
    isr     RPTS  {busy}
            NOP
            RETI
    """


def _timer_only(period, ctrl, busy, until):
    prog = assemble(_timer0(period, TIMER_ONLY.format(ctrl=ctrl, busy=busy)), BASES)
    m = Machine()
    m.load(prog.image(), entry=TEXT)
    m["SP"] = STACK
    m.run(10**6, until=until)
    return m


def test_clock_mode_interrupts_every_second_period():
    # the GO word is the 7th; TINT0 at its cycle + 2 * period * k (pulse mode), at the first
    # reset (TSTAT 0 -> 1) and every second one after it in clock mode
    pulse = _timer_only(50, "2C0h", 0, 10_000)
    clock = _timer_only(50, "3C0h", 0, 10_000)
    go = sum(pulse.profile()[a] for a in range(TEXT, TEXT + 6))
    assert pulse.interrupts()["TINT0"] == (10_000 - go) // 100
    assert clock.interrupts()["TINT0"] == (10_000 - go - 100) // 200 + 1


def test_an_isr_longer_than_the_period_misses_interrupts():
    # period 20 ticks = 40 cycles; the ISR takes entry + 4 + 100 + 4 cycles
    m = _timer_only(20, "2C0h", 99, 10_000)
    assert m.missed_events > 0
    ok = _timer_only(20, "2C0h", 9, 10_000)
    assert ok.missed_events == 0


def test_the_vector_table_follows_ittp():
    # ITTP = IF bits 31-16: the table at ITTP << 8; INT0's vector is its word 1
    prog = assemble(textwrap.dedent("""
        .sect "vectors"
        .word 0, wrong
        .sect "table"
        .word 0, right
        .text
    start   LDI   1, IE
            LDI   10h, R0
            LSH   16, R0
            OR    1, R0         ; ITTP 0x10, INT0 requested
            LDI   R0, IF
            OR    2000h, ST
            NOP
    wrong   LDI   1, R1
            IDLE
    right   LDI   2, R1
            IDLE
    """), {**BASES, "table": 0x1000})
    m = Machine()
    m.load(prog.image(), entry=prog.symbols["start"])
    m["SP"] = STACK
    assert m.run(100).status == "idle" and m["R1"] == 2 and m["IF"] == 0x100000
