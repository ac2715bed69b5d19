"""TMS320C3x instruction words: registers, conditions, addressing-mode codes, opcode tables.

Facts from TI SPRU031 ch. 10 (formats) and ch. 13 (encodings); the field layouts are in
docs/assembler.md.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "REGISTERS", "REGISTER_NAMES", "CONDITIONS", "CONDITION_NAMES", "G_REG", "G_DIRECT",
    "G_INDIRECT", "G_IMMEDIATE", "INDIRECT_IR0", "INDIRECT_IR1", "INDIRECT_PLAIN",
    "INDIRECT_BITREV", "GeneralOp", "GENERAL", "THREE_OP", "StoreParallel",
    "STORE_PARALLEL", "MPY_PARALLEL", "MPY_PARALLEL_OPERANDS", "CONTROL", "GENERAL_BY_OPCODE",
    "THREE_BY_OPCODE", "STORE_PARALLEL_BY_OPCODE", "DOUBLE_BY_OPCODE", "MPY_BY_OPCODE",
    "short_float", "short_float_value",
]

# §3.1 register file, numbered as the 5-bit register fields hold them
REGISTER_NAMES = (
    "R0", "R1", "R2", "R3", "R4", "R5", "R6", "R7",
    "AR0", "AR1", "AR2", "AR3", "AR4", "AR5", "AR6", "AR7",
    "DP", "IR0", "IR1", "BK", "SP", "ST", "IE", "IF", "IOF", "RS", "RE", "RC",
)
REGISTERS = {name: num for num, name in enumerate(REGISTER_NAMES)}
EXTENDED = range(8)          # R0-R7: the only registers float operands and 3-bit fields name
RC = REGISTERS["RC"]
DP = REGISTERS["DP"]

# §13 condition codes (5-bit field); the first name of each code is the one printed
_CONDITION_ALIASES = (
    (0x00, "U"), (0x01, "LO", "C"), (0x02, "LS"), (0x03, "HI"), (0x04, "HS", "NC"),
    (0x05, "EQ", "Z"), (0x06, "NE", "NZ"), (0x07, "LT", "N"), (0x08, "LE"), (0x09, "GT", "P"),
    (0x0A, "GE", "NN"), (0x0C, "NV"), (0x0D, "V"), (0x0E, "NUF"), (0x0F, "UF"),
    (0x10, "NLV"), (0x11, "LV"), (0x12, "NLUF"), (0x13, "LUF"), (0x14, "ZUF"),
)
CONDITIONS = {name: row[0] for row in _CONDITION_ALIASES for name in row[1:]}
CONDITION_NAMES = {row[0]: row[1] for row in _CONDITION_ALIASES}

# §10 G field of the general format (how src16 is read)
G_REG, G_DIRECT, G_INDIRECT, G_IMMEDIATE = 0, 1, 2, 3

# §6 indirect modification field (5 bits): 0-7 displacement, 8-15 with IR0, 16-23 with IR1;
# within each group +/- pre-index, ++/-- pre-modify, ++/-- post-modify, ++/-- post circular
INDIRECT_IR0, INDIRECT_IR1 = 0x08, 0x10
INDIRECT_PLAIN = 0x18        # *ARn
INDIRECT_BITREV = 0x19       # *ARn++(IR0)B


@dataclass(frozen=True)
class GeneralOp:
    """One general-format instruction (SPRU031 ch. 13 page): opcode and operand classes.

    ``src`` / ``dst``: ``"F"`` R0-R7, ``"A"`` any register, ``None`` no such operand.
    ``imm``: how an immediate source is held: ``"float"`` (short float), ``"int"`` (signed
    16 bits), ``"uint"`` (unsigned 16 bits), ``None`` (no immediate form).
    ``modes``: the G values the instruction accepts.
    """

    opcode: int
    src: str | None
    dst: str | None
    imm: str | None
    modes: tuple[int, ...] = (G_REG, G_DIRECT, G_INDIRECT, G_IMMEDIATE)


_ALL = (G_REG, G_DIRECT, G_INDIRECT, G_IMMEDIATE)
_MEM = (G_DIRECT, G_INDIRECT)

# general 2-operand format ``000 op6 G dst src`` (SPRU031 ch. 13 opcode fields)
GENERAL = {
    "ABSF": GeneralOp(0x00, "F", "F", "float"), "ABSI": GeneralOp(0x01, "A", "A", "int"),
    "ADDC": GeneralOp(0x02, "A", "A", "int"), "ADDF": GeneralOp(0x03, "F", "F", "float"),
    "ADDI": GeneralOp(0x04, "A", "A", "int"), "AND": GeneralOp(0x05, "A", "A", "uint"),
    "ANDN": GeneralOp(0x06, "A", "A", "uint"), "ASH": GeneralOp(0x07, "A", "A", "int"),
    "CMPF": GeneralOp(0x08, "F", "F", "float"), "CMPI": GeneralOp(0x09, "A", "A", "int"),
    "FIX": GeneralOp(0x0A, "F", "A", "float"), "FLOAT": GeneralOp(0x0B, "A", "F", "int"),
    "IDLE": GeneralOp(0x0C, None, None, None, ()),
    "LDE": GeneralOp(0x0D, "F", "F", "float"), "LDF": GeneralOp(0x0E, "F", "F", "float"),
    "LDFI": GeneralOp(0x0F, "F", "F", None, _MEM), "LDI": GeneralOp(0x10, "A", "A", "int"),
    "LDII": GeneralOp(0x11, "A", "A", None, _MEM), "LDM": GeneralOp(0x12, "F", "F", "float"),
    "LSH": GeneralOp(0x13, "A", "A", "int"), "MPYF": GeneralOp(0x14, "F", "F", "float"),
    "MPYI": GeneralOp(0x15, "A", "A", "int"), "NEGB": GeneralOp(0x16, "A", "A", "int"),
    "NEGF": GeneralOp(0x17, "F", "F", "float"), "NEGI": GeneralOp(0x18, "A", "A", "int"),
    "NOP": GeneralOp(0x19, "A", None, None, (G_REG, G_INDIRECT)),
    "NORM": GeneralOp(0x1A, "F", "F", "float"), "NOT": GeneralOp(0x1B, "A", "A", "uint"),
    "POP": GeneralOp(0x1C, None, "A", None, (G_DIRECT,)),
    "POPF": GeneralOp(0x1D, None, "F", None, (G_DIRECT,)),
    "PUSH": GeneralOp(0x1E, None, "A", None, (G_DIRECT,)),
    "PUSHF": GeneralOp(0x1F, None, "F", None, (G_DIRECT,)),
    "OR": GeneralOp(0x20, "A", "A", "uint"), "RND": GeneralOp(0x22, "F", "F", "float"),
    "ROL": GeneralOp(0x23, None, "A", None, (G_IMMEDIATE,)),
    "ROLC": GeneralOp(0x24, None, "A", None, (G_IMMEDIATE,)),
    "ROR": GeneralOp(0x25, None, "A", None, (G_IMMEDIATE,)),
    "RORC": GeneralOp(0x26, None, "A", None, (G_IMMEDIATE,)),
    "RPTS": GeneralOp(0x27, "A", None, "uint"),
    "STF": GeneralOp(0x28, "F", "F", None, _MEM), "STFI": GeneralOp(0x29, "F", "F", None, _MEM),
    "STI": GeneralOp(0x2A, "A", "A", None, _MEM), "STII": GeneralOp(0x2B, "A", "A", None, _MEM),
    "SIGI": GeneralOp(0x2C, None, None, None, ()),
    "SUBB": GeneralOp(0x2D, "A", "A", "int"), "SUBC": GeneralOp(0x2E, "A", "A", "int"),
    "SUBF": GeneralOp(0x2F, "F", "F", "float"), "SUBI": GeneralOp(0x30, "A", "A", "int"),
    "SUBRB": GeneralOp(0x31, "A", "A", "int"), "SUBRF": GeneralOp(0x32, "F", "F", "float"),
    "SUBRI": GeneralOp(0x33, "A", "A", "int"), "TSTB": GeneralOp(0x34, "A", "A", "uint"),
    "XOR": GeneralOp(0x35, "A", "A", "uint"),
    "IACK": GeneralOp(0x36, "A", None, None, _MEM),
}
STORES = ("STF", "STFI", "STI", "STII")           # register first, memory second
ROTATES = {"ROL": 1, "ROLC": 1, "ROR": 0xFFFF, "RORC": 0xFFFF}   # fixed count +1 / -1

# 3-operand format ``001 op6 T dst src1 src2``: mnemonic -> (opcode, register class, has dst)
THREE_OP = {
    "ADDC3": (0x00, "A", True), "ADDF3": (0x01, "F", True), "ADDI3": (0x02, "A", True),
    "AND3": (0x03, "A", True), "ANDN3": (0x04, "A", True), "ASH3": (0x05, "A", True),
    "CMPF3": (0x06, "F", False), "CMPI3": (0x07, "A", False), "LSH3": (0x08, "A", True),
    "MPYF3": (0x09, "F", True), "MPYI3": (0x0A, "A", True), "OR3": (0x0B, "A", True),
    "SUBB3": (0x0C, "A", True), "SUBF3": (0x0D, "F", True), "SUBI3": (0x0E, "A", True),
    "TSTB3": (0x0F, "A", False), "XOR3": (0x10, "A", True),
}


@dataclass(frozen=True)
class StoreParallel:
    """An operation that pairs with a store (SPRU031 ch. 13, ``op || STF/STI`` pages).

    ``kind``: ``"unary"`` (one indirect source), ``"commutative"`` or ``"ordered"`` (a register
    and an indirect source; an ordered one must be written register first).
    """

    opcode: int
    kind: str
    store: str


# parallel-with-store format ``11 op5 ...``; op 0-3 are the double stores and loads
STORE_PARALLEL = {
    "ABSF": StoreParallel(4, "unary", "STF"), "ABSI": StoreParallel(5, "unary", "STI"),
    "ADDF3": StoreParallel(6, "commutative", "STF"),
    "ADDI3": StoreParallel(7, "commutative", "STI"),
    "AND3": StoreParallel(8, "commutative", "STI"), "ASH3": StoreParallel(9, "ordered", "STI"),
    "FIX": StoreParallel(10, "unary", "STI"), "FLOAT": StoreParallel(11, "unary", "STF"),
    "LDF": StoreParallel(12, "unary", "STF"), "LDI": StoreParallel(13, "unary", "STI"),
    "LSH3": StoreParallel(14, "ordered", "STI"), "MPYF3": StoreParallel(15, "commutative", "STF"),
    "MPYI3": StoreParallel(16, "commutative", "STI"), "NEGF": StoreParallel(17, "unary", "STF"),
    "NEGI": StoreParallel(18, "unary", "STI"), "NOT": StoreParallel(19, "unary", "STI"),
    "OR3": StoreParallel(20, "commutative", "STI"), "SUBF3": StoreParallel(21, "ordered", "STF"),
    "SUBI3": StoreParallel(22, "ordered", "STI"), "XOR3": StoreParallel(23, "commutative", "STI"),
}
DOUBLE_STORE = {"STF": 0, "STI": 1}
DOUBLE_LOAD = {"LDF": 2, "LDI": 3}

# parallel multiply with add/subtract ``10 op4 P D1 D2 ...``: (multiply, add/sub) -> op4
MPY_PARALLEL = {
    ("MPYF3", "ADDF3"): 0, ("MPYF3", "SUBF3"): 1, ("MPYI3", "ADDI3"): 2, ("MPYI3", "SUBI3"): 3,
}
# the P field's routing of src1..src4 (1..4: src1, src2 registers; src3, src4 indirect) to the
# two halves, each pair as written (multiply a, b || add/sub c, d; the subtraction is d - c)
MPY_PARALLEL_OPERANDS = {0: ((4, 3), (2, 1)), 1: ((3, 1), (2, 4)),
                         2: ((2, 1), (4, 3)), 3: ((3, 1), (4, 2))}

# control words (SPRU031 ch. 13): base word with every variable field zero
CONTROL = {
    "BR": 0x60000000, "BRD": 0x61000000, "CALL": 0x62000000, "RPTB": 0x64000000,
    "SWI": 0x66000000,
    "Bcond": 0x68000000,        # | B<<25 | D<<21 | cond<<16 | disp16 / reg
    "DBcond": 0x6C000000,       # | B<<25 | ar<<22 | D<<21 | cond<<16 | disp16 / reg
    "CALLcond": 0x70000000,     # | B<<25 | cond<<16 | disp16 / reg
    "TRAPcond": 0x74000020,     # | cond<<16 | n5
    "RETIcond": 0x78000000,     # | cond<<16
    "RETScond": 0x78800000,     # | cond<<16
    "LDFcond": 0x40000000,      # | cond<<23 | G<<21 | dst<<16 | src16
    "LDIcond": 0x50000000,
}


# opcode -> mnemonic, for the disassembler and the simulator's decoder
GENERAL_BY_OPCODE = {spec.opcode: name for name, spec in GENERAL.items()}
THREE_BY_OPCODE = {v[0]: name for name, v in THREE_OP.items()}
STORE_PARALLEL_BY_OPCODE = {spec.opcode: name for name, spec in STORE_PARALLEL.items()}
DOUBLE_BY_OPCODE = {v: k for k, v in {**DOUBLE_STORE, **DOUBLE_LOAD}.items()}
MPY_BY_OPCODE = {v: k for k, v in MPY_PARALLEL.items()}


def short_float(x: float) -> int | None:
    """The 16-bit short float holding ``x`` exactly (SPRU031 §5.3.2), or None if none does.

    ``e4 s1 f11``: value ``(s ? -2 : 1) + f/2**11`` times ``2**e``, e in -7..7; e = -8 is zero.
    """
    if x == 0:
        return 0x8000
    for e in range(-7, 8):
        scaled = x / 2.0 ** e
        if x > 0 and 1 <= scaled < 2:
            frac, sign = (scaled - 1) * 2048, 0
        elif x < 0 and -2 <= scaled < -1:
            frac, sign = (scaled + 2) * 2048, 1
        else:
            continue
        if frac != int(frac):
            return None
        return (e & 0xF) << 12 | sign << 11 | int(frac)
    return None


def short_float_value(field: int) -> float:
    """The value of a 16-bit short float (SPRU031 §5.3.2)."""
    e = (field >> 12) & 0xF
    e = e - 16 if e >= 8 else e
    if e == -8:
        return 0.0
    frac = (field & 0x7FF) / 2048
    return ((-2 + frac) if field & 0x800 else (1 + frac)) * 2.0 ** e
