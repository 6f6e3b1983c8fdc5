"""gym 0.21's legacy seeding, which the paper's datasets were drawn with (see the protocol)."""

from __future__ import annotations

import hashlib
import struct

import numpy as np


def legacy_np_random(seed: int) -> np.random.RandomState:
    """gym 0.21's `seeding.np_random(seed)`: sha512-hash the seed, seed a RandomState by its words.

    `hash_seed` takes the first 8 digest bytes plus 4 zero bytes as little-endian uint32 words,
    the big integer they form is split into base-2**32 digits (least significant first).
    """
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    a = seed % 2**64
    digest = hashlib.sha512(str(a).encode("utf8")).digest()[:8]
    words = struct.unpack("<3I", digest + b"\0" * 4)
    big = sum(w * 2 ** (32 * i) for i, w in enumerate(words))
    digits: list[int] = []
    while big > 0:
        big, mod = divmod(big, 2**32)
        digits.append(mod)
    rng = np.random.RandomState()
    rng.seed(digits or [0])
    return rng
