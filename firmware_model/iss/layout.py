"""The decoded table's columns, the simulator's operation ids, status codes and ST bits.

One row of the int64 table per instruction word (docs/iss.md).  The row names an operation
(``OP``, and ``OP2`` for the second half of a parallel word), its destination registers, up to
two memory operands ``M0`` (the word's bits 7-0 field, or the general format's src16) and ``M1``
(bits 15-8), and four source slots ``S1..S4``, each a kind and a value: a register number, a
pre-decoded immediate (a short float as its 40-bit register image), or which memory operand.
A binary operation computes ``S1 op S2`` (``S3 op S4`` for the second half): the 2-operand
``SUBF src, dst`` is ``S1 = dst, S2 = src``; the 3-operand ``SUBF3 src2, src1, dst`` is
``S1 = src1, S2 = src2`` (TI SPRU031 ch. 13, "Operation" lines).
"""

import numpy as np

# table columns
(C_OP, C_OP2, C_DST, C_DST2, C_COND, C_TARGET, C_DELAYED,
 C_M0, C_M0AR, C_M0D, C_M1, C_M1AR, C_M1D,
 C_S1K, C_S1V, C_S2K, C_S2V, C_S3K, C_S3V, C_S4K, C_S4V, C_WORD,
 C_BASE, C_GUSE, C_GWRITE, C_ACC0, C_ACC1, C_STACK) = range(28)
NCOLS = 28
# the cycle model's columns (pipeline.annotate): base cycles, the register groups the word uses
# in decode and writes in execute (bits G_AR, G_DP, G_SP), the access each memory operand makes
# (ACC_*), and the stack access (STACK_*)
G_AR, G_DP, G_SP = 1, 2, 4
ACC_NONE, ACC_READ, ACC_WRITE = 0, 1, 2
STACK_NONE, STACK_POP, STACK_PUSH = 0, 1, 2

# source slot kinds
SK_NONE, SK_REG, SK_IMM, SK_MEM0, SK_MEM1 = 0, 1, 2, 3, 4
# memory operand mode: -1 none, 0x00-0x19 the indirect mod field (SPRU031 §6.3), or direct
M_NONE, M_DIRECT = -1, 0x20

# operation ids: the simulator's own numbering (the opcodes live in firmware_model.asm.encoding)
_NAMES = (
    "INVALID",
    # float source (the operand is a 40-bit register image)
    "LDF", "ADDF", "SUBF", "MPYF", "CMPF", "NEGF", "ABSF", "FIX", "NORM", "RND", "STF",
    "LDFC",
    # integer source (the operand is 32 bits)
    "LDI", "ADDI", "ADDC", "SUBI", "SUBB", "MPYI", "CMPI", "AND", "ANDN", "OR", "XOR",
    "NOT", "NEGI", "NEGB", "ABSI", "LSH", "ASH", "TSTB", "FLOAT", "STI", "LDIC", "RPTS",
    # no source operand conversion
    "PUSH", "PUSHF", "POP", "POPF", "NOP", "IDLE", "RPTB", "BR", "BCOND", "DBCOND", "CALL",
    "CALLCOND", "RETS", "RETI", "IACK",
)
OPS = {name: i for i, name in enumerate(_NAMES)}
OP_NAMES = _NAMES
globals().update({f"OP_{name}": i for name, i in OPS.items()})   # OP_LDF ... for the loop
_FLOAT_SOURCE_END = OPS["LDI"]
CONTROL_START = OPS["PUSH"]
"""Operations from here on are executed by the loop itself, not by the ALU."""


def _flags(*names):
    return np.array([name in names for name in _NAMES], dtype=np.bool_)


SRC_FLOAT = np.array([0 < i < _FLOAT_SOURCE_END for i in range(len(_NAMES))], dtype=np.bool_)
"""Operations whose sources are read as floats (memory word -> LDF image)."""
DST_FLOAT = _flags("LDF", "ADDF", "SUBF", "MPYF", "NEGF", "ABSF", "NORM", "RND", "LDFC",
                   "FLOAT", "POPF")
"""Operations that write a whole 40-bit image (the others write bits 31-0 of R0-R7)."""
COMPARES = _flags("CMPF", "CMPI", "TSTB")
"""Flags only, no destination."""

# ST bits (SPRU031 §3.1.7)
ST_C, ST_V, ST_Z, ST_N, ST_UF, ST_LV, ST_LUF = 0x01, 0x02, 0x04, 0x08, 0x10, 0x20, 0x40
ST_OVM, ST_RM, ST_GIE = 0x80, 0x100, 0x2000
ST_CF, ST_CE, ST_CC = 0x400, 0x800, 0x1000       # cache freeze, enable, clear
ARITH, LOGIC, FLOATING = 0x1F, 0x1E, 0x1E       # bits an operation writes (LV/LUF: ORed only)
FLAG_MASK = np.zeros(len(_NAMES), dtype=np.int64)
"""Status bits each operation rewrites when its flags are written (SPRU031 ch. 13 pages)."""
for _name in ("ADDI", "ADDC", "SUBI", "SUBB", "CMPI", "NEGI", "NEGB"):
    FLAG_MASK[OPS[_name]] = ARITH                  # N Z V C UF
for _name in ("LDI", "AND", "ANDN", "OR", "XOR", "NOT", "TSTB", "MPYI", "ABSI", "LSH", "ASH",
              "POP"):
    FLAG_MASK[OPS[_name]] = LOGIC                  # N Z V UF, C kept (LSH/ASH set C: below)
FLAG_MASK[OPS["LSH"]] = FLAG_MASK[OPS["ASH"]] = ARITH
for _name in ("LDF", "ADDF", "SUBF", "MPYF", "CMPF", "NEGF", "ABSF", "FIX", "NORM", "FLOAT",
              "POPF"):
    FLAG_MASK[OPS[_name]] = FLOATING
FLAG_MASK[OPS["RND"]] = FLOATING & ~ST_Z           # RND leaves Z [TI 13-202]

# run status
RUN_BUDGET, RUN_IDLE, RUN_SELF, RUN_FAULT, RUN_INVALID, RUN_NOCODE, RUN_LIMIT = range(7)
STATUS_NAMES = ("budget", "idle", "branch-to-self", "memory fault", "invalid instruction",
                "no code", "cycle limit")

# the loop's control vector: pc, pending delayed-branch count and target, fault address; the
# cycle model's state: cycles so far (the next word's earliest decode cycle), each register
# group's ready cycle, whether the next word is a repeated RPTS word (not fetched again) and
# whether the repeat running is an RPTS
K_PC, K_DELAY, K_DTARGET, K_FAULT, K_CYCLES, K_READY_AR, K_READY_DP, K_READY_SP, \
    K_NOFETCH, K_RPTS = range(10)
# interrupts and devices (interrupts.py, devices.py): the cycle at which the loop next looks at
# them (its one compare a word), the decode cycle of the word running (a device access's
# time), the run's cycle limit, whether the CPU waits in IDLE, the cycles spent waiting there,
# the entry cost, interrupts taken per IF bit (12), events that found their IF bit still set
K_NEXT, K_NOW, K_LIMIT, K_IDLING, K_IDLE_CYCLES, K_ENTRY = range(10, 16)
K_TAKEN = 16
IF_BITS = 12
K_MISSED = K_TAKEN + IF_BITS
# timers 0 and 1, TIMER_SLOTS each from K_TIMER: global control (as written), the count at the
# last rebase and the cycle of that tick, period, running, the cycle of the next TINT
K_TIMER = K_MISSED + 1
T_CTRL, T_BASE, T_BASE_CYCLE, T_PERIOD, T_RUNNING, T_NEXT = range(6)
TIMER_SLOTS = 6
# the photo switch: its IF bit, the cycle its times count from (-1 until timer 1 starts), the
# next edge's index, the edge count and where its offsets start in ctl; the ADC: codes per
# channel, each channel's next code, where the codes start (channel-major); the host link:
# capacity, words written, words dropped, where its words start
K_PULSE_BIT = K_TIMER + 2 * TIMER_SLOTS
K_PULSE_ORIGIN, K_PULSE_NEXT, K_PULSE_N, K_PULSE_AT = range(K_PULSE_BIT + 1, K_PULSE_BIT + 5)
K_ADC_N, K_ADC_NEXT0, K_ADC_NEXT1, K_ADC_AT = range(K_PULSE_AT + 1, K_PULSE_AT + 5)
K_HOST_CAP, K_HOST_N, K_HOST_DROPPED, K_HOST_AT = range(K_ADC_AT + 1, K_ADC_AT + 5)
NCTL = K_HOST_AT + 1
"""Slots before the devices' variable parts (pulse offsets, ADC codes, host-link words), which
follow in the same vector."""
NEVER = 1 << 62
"""A cycle no run reaches: an event that will not come."""

# memory resources a page belongs to (pipeline.page_costs): the on-chip blocks, the external
# bus, the peripheral bus; a page's cost word is resource | wait states << 4
R_RAM0, R_RAM1, R_BUS, R_PERIPH = 0, 1, 2, 3

PAGE_BITS = 8
PAGE = 1 << PAGE_BITS
NPAGES = 1 << (24 - PAGE_BITS)
