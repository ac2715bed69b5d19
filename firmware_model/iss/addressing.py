"""Effective addresses: direct, and every indirect mode of the C3x (SPRU031 §6.3-§6.8).

The functions return the address and the auxiliary register's new value; the caller writes it
back, so that a word with two memory operands on one ARn can keep the one TI says is kept.
ARn arithmetic is on 32 bits, addresses are its 24 LSBs.
"""

from numba import njit

M24 = 0xFFFFFF
M32 = 0xFFFFFFFF
_AR0, _DP, _IR0, _IR1, _BK = 8, 16, 17, 18, 19

__all__ = ["effective_address", "circular", "bit_reversed"]


@njit(cache=True)
def circular(ar, step, bk):
    """ARn after a circular step (§6.7): the buffer starts at a multiple of 2**K, K the
    smallest with 2**K > BK; the index wraps into 0..BK-1 by one BK."""
    k = 0
    while (1 << k) <= bk:
        k += 1
    low = (1 << k) - 1
    index = (ar & low) + step
    if index >= bk:
        index -= bk
    elif index < 0:
        index += bk
    return ((ar & ~low) | (index & low)) & M32


@njit(cache=True)
def _reverse24(x):
    r = 0
    for _ in range(24):
        r = (r << 1) | (x & 1)
        x >>= 1
    return r


@njit(cache=True)
def bit_reversed(ar, ir0):
    """ARn + IR0 with the carry propagated to the right (§6.8), on the 24 address bits."""
    s = _reverse24(_reverse24(ar & M24) + _reverse24(ir0 & M24)) & M24
    return (ar & ~M24 & M32) | s


@njit(cache=True, inline="always")
def effective_address(mode, arn, disp, regs):
    """(address, new ARn) of a memory operand; ``mode`` is the 5-bit mod field or direct."""
    if mode == 0x20:                                    # direct: DP page, 16-bit offset
        return ((regs[_DP] & 0xFF) << 16) | disp, -1
    a = regs[_AR0 + arn]
    if mode == 0x18:                                    # *ARn
        return a & M24, a
    if mode == 0x19:                                    # *ARn++(IR0)B
        return a & M24, bit_reversed(a, regs[_IR0])
    group = mode >> 3
    if group == 0:
        d = disp
    else:                                               # IR0 / IR1, signed 32 bits
        d = regs[_IR0] if group == 1 else regs[_IR1]
        if d & 0x80000000:
            d -= 1 << 32
    kind = mode & 7
    if kind == 0:
        return (a + d) & M24, a
    if kind == 1:
        return (a - d) & M24, a
    if kind == 2:
        a = (a + d) & M32
        return a & M24, a
    if kind == 3:
        a = (a - d) & M32
        return a & M24, a
    if kind == 4:
        return a & M24, (a + d) & M32
    if kind == 5:
        return a & M24, (a - d) & M32
    if kind == 6:
        return a & M24, circular(a, d, regs[_BK])
    return a & M24, circular(a, -d, regs[_BK])
