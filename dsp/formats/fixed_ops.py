"""The TMS320C3x integer instructions of the fixed-point routines in dsp.formats.fixed.

Each ``*_ops`` function gives, by mnemonic, the instructions the firmware runs for one op of
dsp.formats.fixed on a Q format (e.g. ``mpy_ops``: the MPYI limb recipe of a product);
dsp.formats.fixed_arith charges them and firmware_model turns them into cycles.  Derivations in
docs/arithmetic-fixed.md, section 6.
"""

from __future__ import annotations

from collections import Counter

from dsp.formats.fixed import Overflow, QFormat, Rounding, product_format

__all__ = [
    "mpy_ops", "add_ops", "sub_ops", "neg_ops", "compare_ops", "quantize_ops", "mac_ops",
    "normalise_ops",
]


def mpy_ops(qa: QFormat, qb: QFormat) -> dict[str, int]:
    """C3x instructions for the exact product ``Q(wa+wb, fa+fb)``.

    One ``MPYI`` (24x24 bits, low 32 bits of the product) when both words are
    at most 24 bits and ``wa + wb <= 32``; otherwise 16-bit limbs, one
    ``MPYI`` per limb pair, and shift/add-with-carry recombination into
    ``ceil((wa+wb)/32)`` registers (derivation in docs/arithmetic-fixed.md).
    """
    wa, wb = qa.word, qb.word
    if wa <= 24 and wb <= 24 and wa + wb <= 32:
        return {"MPYI": 1}
    na, nb = -(-wa // 16), -(-wb // 16)
    ops = _split_ops(na) + _split_ops(nb)
    ops["MPYI"] += na * nb
    ops += _combine_ops(na, nb, -(-(wa + wb) // 32))
    return dict(ops)


def add_ops(q: QFormat, overflow: Overflow) -> dict[str, int]:
    """C3x instructions of ``add``.

    Saturation of a 32-bit word is free with ST.OVM = 1.
    """
    return _addsub_ops(q, overflow, "ADDI", "ADDC")


def sub_ops(q: QFormat, overflow: Overflow) -> dict[str, int]:
    """C3x instructions of ``sub`` (``SUBI``/``SUBB``)."""
    return _addsub_ops(q, overflow, "SUBI", "SUBB")


def neg_ops(q: QFormat, overflow: Overflow) -> dict[str, int]:
    """C3x instructions of ``neg`` (``NEGI``, + ``NEGB`` high word)."""
    nw = _words(q.word)
    ops = Counter({"NEGI": 1, "NEGB": nw - 1})
    if overflow is Overflow.SATURATE and q.word not in (32, 64):
        ops += Counter({"CMPI": 1, "LDIcond": nw})  # only -min overflows, to max
    elif overflow is Overflow.SATURATE and q.word == 64:
        ops["LDIcond"] += 2  # V after NEGB selects the stored max words
    ops += _wrap_ops(q.word, overflow)
    return _clean(ops)


def compare_ops(q: QFormat) -> dict[str, int]:
    """C3x instructions that set the flags for ``compare``."""
    if q.word <= 32:
        return {"CMPI": 1}
    return {"SUBI": 1, "SUBB": 1, "OR": 1}  # SUBI3/SUBB3 to temps, OR3 for Z


def quantize_ops(src_word: int, src_frac: int, dst: QFormat, rounding: Rounding,
                 overflow: Overflow | None) -> dict[str, int]:
    """C3x instructions to requantize ``Q(src_word, src_frac)``.

    Rounding bias add, then the ``ASH``/``LSH``/``OR`` word shuffle, then the
    range fit (``overflow=None``: the value is known to fit, no check).
    """
    shift = src_frac - dst.frac
    ns, nd = _words(src_word), _words(dst.word)
    ops = _round_ops(rounding, ns) if shift > 0 else Counter()
    for k in range(nd):
        ops += _shift_word_ops(32 * k + shift, ns)
    excess = (src_word - src_frac) - dst.int_bits
    if excess == 0 and shift > 0 and rounding not in (Rounding.FLOOR, Rounding.TOWARD_ZERO):
        excess = 1  # rounding up from the largest value can carry out
    if overflow is Overflow.SATURATE and excess > 0:
        if excess <= 32 * nd - dst.word:  # excess bits still in the result registers
            ops += Counter({"CMPI": 2, "LDIcond": 2 * nd})
        else:  # ASH3 the bits above the destination out of the source, test them
            ops += Counter({"ASH": 1, "CMPI": 2 * -(-excess // 32), "LDIcond": 2 * nd})
    elif overflow is Overflow.WRAP and excess > 0:
        ops += _wrap_ops(dst.word, overflow)
    return _clean(ops)


def mac_ops(qacc: QFormat, qa: QFormat, qb: QFormat, rounding: Rounding,
            overflow: Overflow) -> dict[str, int]:
    """C3x instructions of ``mac``: product, align, add."""
    wp, fp = product_format(qa, qb)
    ops = Counter(mpy_ops(qa, qb))
    ops += Counter(quantize_ops(wp, fp, qacc, rounding, None))
    ops += Counter(add_ops(qacc, overflow))
    return _clean(ops)


def normalise_ops(q: QFormat) -> dict[str, int]:
    """The integer instructions of one normalised store and reload of a ``q`` register: its
    exponent by FLOAT (PUSHF, POP, ASH of the float image's exponent field), the shift count
    (SUBI), the mantissa shift out and back (ASH, per 32-bit word of ``q``)."""
    w = _words(q.word)
    return {"FLOAT": 1, "PUSHF": 1, "POP": 1, "ASH": 1 + 2 * w, "SUBI": 1}


# ------------------------------------------------------ private: C3x op counts

def _words(bits: int) -> int:
    return -(-bits // 32)


def _clean(ops: Counter) -> dict[str, int]:
    return {k: v for k, v in ops.items() if v}


def _split_ops(n: int) -> Counter:
    """Extract ``n`` 16-bit limbs: low unsigned (AND/LSH), top ASH."""
    ops = Counter()
    for k in range(n if n > 1 else 0):
        top = k == n - 1
        if top and k % 2 == 0:
            continue  # the top limb alone in its register is already sign-extended
        ops["ASH" if top else ("LSH" if k % 2 else "AND")] += 1
    return ops


def _combine_ops(na: int, nb: int, nr: int) -> Counter:
    """Sum limb products ``p_ij * 2**(16(i+j))`` into ``nr`` words."""
    parts = [(i + j, i == na - 1 or j == nb - 1) for i in range(na) for j in range(nb)]
    ops, fill = Counter(), None  # fill: None, "zero" or "sign" (from a signed init)
    for k in range(nr):
        pick = _pick_init(parts, k, nr)
        if pick is not None:
            parts.remove(pick)
            fill = "sign" if pick[1] else "zero"
        elif fill == "sign":
            ops["ASH"] += 1  # ASH3 31: sign word of the register below
            fill = "copy"
        else:
            ops["LDI"] += 1  # LDI 0, or a copy of the sign word
    for offset, signed in parts:
        ops += _add_part_ops(offset, signed, nr)
    return ops


def _pick_init(parts, k: int, nr: int):
    """A product that can be register ``k``'s first value (MPYI3 dst)."""
    here = [p for p in parts if p[0] == 2 * k]
    for p in sorted(here, key=lambda p: p[1]):
        higher = any(o > 2 * k + 1 and o % 2 == 0 for o, _ in parts)
        if not p[1] or k == nr - 1 or not higher:
            return p
    return None


def _add_part_ops(offset: int, signed: bool, nr: int) -> Counter:
    """ADDI/ADDC chain for one 32-bit product at bit ``16 * offset``."""
    k = offset // 2
    ops = Counter({"ADDI": 1})
    if offset % 2:  # split: LSH3 16 -> low half, ASH/LSH -16 -> high half
        ops["LSH"] += 1
        if k + 1 < nr:
            ops["ASH" if signed else "LSH"] += 1
            ops["ADDC"] += 1
        k += 1
    above = nr - 1 - k
    if above > 0:
        ops["ASH"] += signed  # sign word ASH3 31, else ADDC #0 carries
        ops["ADDC"] += above
    return ops


def _round_ops(rounding: Rounding, ns: int) -> Counter:
    """Bias add before the shift, over ``ns`` source registers."""
    chain = Counter({"ADDI": 1, "ADDC": ns - 1})
    if rounding is Rounding.FLOOR:
        return Counter()
    if rounding is Rounding.HALF_UP:  # + 2**(s-1)
        return chain
    if rounding is Rounding.TOWARD_ZERO:  # + (sign >>> (32-s)) = 2**s - 1 if negative
        return Counter({"ASH": 1, "LSH": 1}) + chain
    if rounding is Rounding.HALF_AWAY:  # + 2**(s-1) + sign (sign = 0 or -1)
        return Counter({"ASH": 1}) + chain + chain
    return Counter({"LSH": 1, "AND": 1}) + chain + chain  # HALF_EVEN: + 2**(s-1)-1 + bit s


def _shift_word_ops(bit: int, ns: int) -> Counter:
    """One destination register from source bits ``bit..bit+31``."""
    w, r = bit // 32, bit % 32
    if w >= ns or (w == ns - 1 and r):
        return Counter({"ASH": 1})  # from the top register (or its sign)
    if w + (r > 0) < 0:
        return Counter({"LDI": 1})  # all zero bits
    if r == 0:
        return Counter()  # whole register, no instruction
    if w < 0:
        return Counter({"LSH": 1})
    return Counter({"LSH": 2, "OR": 1})  # straddles two registers


def _wrap_ops(word: int, overflow: Overflow) -> Counter:
    if overflow is Overflow.WRAP and word % 32:
        return Counter({"ASH": 2})  # sign-extend the top register: ASH left, ASH right
    return Counter()


def _addsub_ops(q: QFormat, overflow: Overflow, low: str, carry: str) -> dict[str, int]:
    nw = _words(q.word)
    ops = Counter({low: 1, carry: nw - 1})
    if overflow is Overflow.SATURATE:
        if q.word == 64:  # sat words = sign XOR 0x7FFFFFFF / 0xFFFFFFFF, LDIV after ADDC
            ops += Counter({"ASH": 1, "XOR": 2, "LDIcond": 2})
        elif q.word != 32:  # 32 bits: ST.OVM = 1 saturates in hardware
            ops += Counter({"CMPI": 2, "LDIcond": 2 * nw})
    ops += _wrap_ops(q.word, overflow)
    return _clean(ops)
