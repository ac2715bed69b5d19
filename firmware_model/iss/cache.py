"""The 64-word instruction cache: 2 segments x 32 words, LRU, a present bit per word.

SPRU031 §4.5 (docs/iss.md "Cycles"): each segment holds a 19-bit segment start address
(the word address >> 5) and 32 present bits.  A fetch whose segment is held and whose word is
present is a hit; a held segment without the word loads that word (a word miss); an address
in neither segment replaces the least recently used one, clearing its present bits (a segment
miss).  ST.CE enables the cache, ST.CF freezes it (hits are served, nothing is loaded and the
LRU order is kept), ST.CC clears it (the bit then reads 0).

State, one ``int64`` vector (``empty_cache``): the two segment addresses (-1 empty), the
segment to replace next, then 2 x 32 present bits.
"""

import numpy as np
from numba import njit

from . import layout as L

__all__ = ["cache_fetch", "cache_clear", "empty_cache", "CACHE_WORDS"]

SEGMENTS, SEGMENT_WORDS = 2, 32
CACHE_WORDS = SEGMENTS * SEGMENT_WORDS
_LRU, _PRESENT = 2, 3


def empty_cache():
    """A cleared cache: no segment held, segment 0 replaced first."""
    cache = np.zeros(_PRESENT + CACHE_WORDS, dtype=np.int64)
    cache[:SEGMENTS] = -1
    return cache


@njit(cache=True, inline="always")
def cache_clear(cache):
    for i in range(SEGMENTS):
        cache[i] = -1
    for i in range(CACHE_WORDS):
        cache[_PRESENT + i] = 0
    cache[_LRU] = 0


@njit(cache=True, inline="always")
def cache_fetch(cache, pc, st):
    """True if the word at ``pc`` is served by the cache; a miss loads it (unless frozen)."""
    if not st & L.ST_CE:
        return False
    tag = pc >> 5
    word = pc & 31
    frozen = st & L.ST_CF
    for s in range(SEGMENTS):
        if cache[s] == tag:
            i = _PRESENT + s * SEGMENT_WORDS + word
            hit = cache[i] != 0
            if not frozen:
                cache[i] = 1
                cache[_LRU] = 1 - s
            return hit
    if not frozen:
        s = cache[_LRU]
        cache[s] = tag
        base = _PRESENT + s * SEGMENT_WORDS
        for i in range(SEGMENT_WORDS):
            cache[base + i] = 0
        cache[base + word] = 1
        cache[_LRU] = 1 - s
    return False
