"""States packed into sortable integer codes (the explorer's deduplication and order)."""

from __future__ import annotations

import numpy as np

#: Bits of a state code word (int64, kept non-negative).
WORD_BITS = 63


class StateCodes:
    """States packed into integer codes, each variable in just the bits its range needs (the first
    variable most significant), so that sorting codes sorts states lexicographically (PRISM's
    order) and the size of a code follows the variables' bits, not the product of their ranges.
    Up to 63 bits a code is one int64; beyond, several words viewed as one big-endian byte string
    (numpy's ``V`` dtype, which ``np.unique``, ``searchsorted`` and ``isin`` order bytewise).

    >>> codes = StateCodes(np.array([0, 0]), np.array([1, 2]))
    >>> codes.encode(np.array([[1, 0], [0, 2]])).tolist(), codes.decode(np.array([4, 2])).tolist()
    ([4, 2], [[1, 0], [0, 2]])
    >>> wide = StateCodes(np.zeros(3, np.int64), np.array([2**40, 2**40, 1]))
    >>> S = np.array([[2**40, 5, 1], [3, 2**40, 0]])
    >>> wide.words, wide.decode(wide.encode(S)).tolist() == S.tolist()
    (2, True)
    """

    def __init__(self, lows: np.ndarray, highs: np.ndarray):
        self.lows = lows
        bits = [int(span).bit_length() for span in highs - lows]
        word, used, self.word_of, self.shift = 0, 0, [], []
        for b in bits:
            if used + b > WORD_BITS:
                word, used = word + 1, 0
            self.word_of.append(word)
            self.shift.append(used)
            used += b
        self.words = word + 1
        # within a word the first variable is the most significant: shift from the word's top
        tops = [sum(b for b, w in zip(bits, self.word_of) if w == word) for word in range(self.words)]
        self.shift = np.array([tops[w] - s - b for w, s, b in zip(self.word_of, self.shift, bits)], dtype=np.int64)
        self.word_of = np.array(self.word_of, dtype=np.int64)
        self.mask = np.array([(1 << b) - 1 for b in bits], dtype=np.int64)
        self.columns = [np.flatnonzero(self.word_of == w) for w in range(self.words)]

    def encode(self, S: np.ndarray) -> np.ndarray:
        if not S.shape[1]:
            return np.zeros(len(S), np.int64)
        fields = (S - self.lows) << self.shift
        words = np.stack([fields[:, cols].sum(axis=1) for cols in self.columns], axis=1)
        if self.words == 1:
            return words[:, 0]
        return np.ascontiguousarray(words.astype(">i8")).view(f"V{8 * self.words}").ravel()

    def decode(self, codes: np.ndarray) -> np.ndarray:
        if self.words == 1:
            words = np.asarray(codes, dtype=np.int64)[:, None]
        else:
            words = np.ascontiguousarray(codes).view(">i8").reshape(len(codes), self.words).astype(np.int64)
        return ((words[:, self.word_of] >> self.shift) & self.mask) + self.lows
