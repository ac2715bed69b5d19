"""What one operation computes: ``alu(op, a, b, st) -> (result, status bits)``.

Floating point goes through ``dsp.formats.c3x``'s kernels on register images (bit-exact by
construction).  The integer rules are written from SPRU031 ch. 13's status-bit lines: 32-bit
two's complement; C is the carry out of bit 31 for additions and the borrow for subtractions;
V the signed overflow (LV latches it); UF = 0; with ST.OVM an overflowing ADDI/SUBI/NEGI/ABSI/
MPYI saturates to 7FFFFFFF / 80000000 (§3.1.7).  Shift counts are the 7 LSBs of the count,
signed (positive: left); C is the last bit shifted out, 0 for a zero count; V = 0 (LSH/ASH
pages).
"""

from numba import njit

from dsp.formats import c3x

from . import layout as L

M32 = 0xFFFFFFFF
__all__ = ["alu", "image_flags"]


@njit(cache=True)
def _nz(r):
    """N and Z of a 32-bit result."""
    if r == 0:
        return L.ST_Z
    return L.ST_N if r & 0x80000000 else 0


@njit(cache=True)
def image_flags(r):
    """N and Z of a 40-bit register image (LDF's rule): Z when the exponent is -128."""
    if (r >> 32) & 0xFF == 0x80:
        return L.ST_Z
    return L.ST_N if r & 0x80000000 else 0


@njit(cache=True)
def _overflowed(r, v, st, positive):
    """Result and flags after a V; OVM saturates toward the true result's sign."""
    if not v:
        return r, 0
    if st & L.ST_OVM:
        r = 0x7FFFFFFF if positive else 0x80000000
    return r, L.ST_V | L.ST_LV


@njit(cache=True)
def _add(a, b, cin, st):
    s = a + b + cin
    r = s & M32
    v = ((a ^ r) & (b ^ r)) >> 31 & 1
    r, fl = _overflowed(r, v, st, not (a & 0x80000000))
    return r, fl | _nz(r) | (s >> 32 & 1)


@njit(cache=True)
def _sub(a, b, bin_, st):
    s = a - b - bin_
    r = s & M32
    v = ((a ^ b) & (a ^ r)) >> 31 & 1
    r, fl = _overflowed(r, v, st, not (a & 0x80000000))
    return r, fl | _nz(r) | (1 if s < 0 else 0)


@njit(cache=True)
def _signed(x, bits):
    x &= (1 << bits) - 1
    return x - (1 << bits) if x >> (bits - 1) else x


@njit(cache=True)
def _shift(value, count, arithmetic):
    """LSH / ASH: (result, C)."""
    n = _signed(count, 7)
    if n == 0:
        return value, 0
    if n > 0:
        r = (value << n) & M32 if n < 32 else 0
        c = (value >> (32 - n)) & 1 if n <= 32 else 0
        return r, c
    n = -n
    if arithmetic:
        s = _signed(value, 32)
        return (s >> min(n, 63)) & M32, (s >> min(n - 1, 63)) & 1
    r = value >> n if n < 32 else 0
    c = (value >> (n - 1)) & 1 if n <= 32 else 0
    return r, c


@njit(cache=True)
def alu(op, a, b, st):
    """``a op b`` (``op b`` for a unary operation) -> (result, status bits it sets).

    Float operands and results are 40-bit images; integer ones 32-bit (0 .. 2**32 - 1).
    """
    if op == L.OP_LDF or op == L.OP_LDFC or op == L.OP_POPF:
        return b, image_flags(b)
    if op == L.OP_ADDF:
        return c3x.addf_st(a, b)
    if op == L.OP_SUBF:
        return c3x.subf_st(a, b)
    if op == L.OP_MPYF:
        return c3x.mpyf_st(a, b)
    if op == L.OP_CMPF:
        return 0, c3x.cmpf_st(a, b)
    if op == L.OP_NEGF:
        return c3x.negf_st(b)
    if op == L.OP_ABSF:
        return c3x.absf_st(b)
    if op == L.OP_RND:
        return c3x.rnd_st(b)
    if op == L.OP_NORM:
        return c3x.norm_st(b)
    if op == L.OP_FIX:
        r, fl = c3x.fix_st(b)
        return r & M32, fl
    if op == L.OP_FLOAT:
        return c3x.float_st(_signed(b, 32))
    if op == L.OP_STF:
        return c3x.stf_k(b), 0
    if op == L.OP_LDI or op == L.OP_LDIC or op == L.OP_POP:
        return b, _nz(b)
    if op == L.OP_STI:
        return b, 0
    if op == L.OP_ADDI:
        return _add(a, b, 0, st)
    if op == L.OP_ADDC:
        return _add(a, b, st & L.ST_C, st)
    if op == L.OP_SUBI or op == L.OP_CMPI:
        return _sub(a, b, 0, st)
    if op == L.OP_SUBB:
        return _sub(a, b, st & L.ST_C, st)
    if op == L.OP_NEGI:
        return _sub(0, b, 0, st)
    if op == L.OP_NEGB:
        return _sub(0, b, st & L.ST_C, st)
    if op == L.OP_AND or op == L.OP_TSTB:
        r = a & b
        return r, _nz(r)
    if op == L.OP_ANDN:
        r = a & ~b & M32
        return r, _nz(r)
    if op == L.OP_OR:
        r = a | b
        return r, _nz(r)
    if op == L.OP_XOR:
        r = a ^ b
        return r, _nz(r)
    if op == L.OP_NOT:
        r = ~b & M32
        return r, _nz(r)
    if op == L.OP_ABSI:
        s = _signed(b, 32)
        r, fl = _overflowed(abs(s) & M32, s == -0x80000000, st, True)
        return r, fl | _nz(r)
    if op == L.OP_MPYI:
        p = _signed(a, 24) * _signed(b, 24)
        r, fl = _overflowed(p & M32, p != _signed(p, 32), st, p > 0)
        return r, fl | _nz(r)
    if op == L.OP_LSH or op == L.OP_ASH:
        r, c = _shift(a, b, op == L.OP_ASH)
        return r, _nz(r) | c
    return 0, 0
