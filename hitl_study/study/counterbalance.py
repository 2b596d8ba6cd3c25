"""Counterbalancing the order of methods across participants.

Balanced Latin squares (Williams 1949; Bradley 1958): every condition appears once in every position
and every ordered pair of adjacent conditions appears equally often. For an odd number of conditions
this needs two squares (each row and its mirror), 2n rows in all.
"""

from __future__ import annotations

import numpy as np


def balanced_latin_square(n: int) -> list[list[int]]:
    """Rows of a balanced Latin square of ``n`` conditions (indices 0..n-1).

    Parameters
    ----------
    n : int
        Number of conditions, >= 1.

    Returns
    -------
    list of list of int
        ``n`` rows for even ``n``, ``2n`` rows for odd ``n`` (the square followed by its rows
        reversed).

    Notes
    -----
    Row ``r`` of the first square is ``(r + s_j) mod n`` with the zig-zag sequence
    ``s = 0, 1, n-1, 2, n-2, ...``. For odd ``n`` that square alone is not carry-over balanced; adding
    each row reversed makes every ordered adjacent pair occur exactly twice.

    References
    ----------
    .. [1] Williams, E. J. (1949). Experimental designs balanced for the estimation of residual effects
       of treatments. Australian Journal of Scientific Research, 2(3), 149-168.
    .. [2] Bradley, J. V. (1958). Complete counterbalancing of immediate sequential effects in a Latin
       square design. JASA, 53(282), 525-528.

    Examples
    --------
    >>> balanced_latin_square(4)
    [[0, 1, 3, 2], [1, 2, 0, 3], [2, 3, 1, 0], [3, 0, 2, 1]]
    >>> len(balanced_latin_square(3))
    6
    """
    if n < 1:
        raise ValueError(f"need at least one condition, got n={n}")
    zigzag = [0]
    low, high = 1, n - 1
    while len(zigzag) < n:
        zigzag.append(low)
        low += 1
        if len(zigzag) < n:
            zigzag.append(high)
            high -= 1
    rows = [[(r + s) % n for s in zigzag] for r in range(n)]
    if n % 2 == 1 and n > 1:
        rows += [list(reversed(row)) for row in rows]
    return rows


def method_order(
    methods: list[str], scheme: str, participant_index: int, seed: int = 0
) -> tuple[list[str], int]:
    """The method order of the participant in counterbalancing slot ``participant_index``.

    Parameters
    ----------
    methods : list of str
        Method ids in protocol order.
    scheme : {"balanced-latin-square", "random", "fixed"}
    participant_index : int
        0-based slot (see :func:`next_slot`).
    seed : int
        Seed of the ``random`` scheme.

    Returns
    -------
    order : list of str
    row : int
        Row of the square (``balanced-latin-square``), else ``participant_index``.
    """
    if scheme == "balanced-latin-square":
        rows = balanced_latin_square(len(methods))
        row = participant_index % len(rows)
        return [methods[i] for i in rows[row]], row
    if scheme == "random":
        rng = np.random.default_rng([seed, participant_index])
        return [methods[i] for i in rng.permutation(len(methods))], participant_index
    if scheme == "fixed":
        return list(methods), participant_index
    raise ValueError(f"unknown counterbalancing scheme {scheme!r}")


def next_slot(completed_slots: list[int], held_slots: list[int]) -> int:
    """Choose the counterbalancing slot of a new participant.

    A slot counts as used when its session completes: the new participant takes the lowest slot that
    is neither completed nor held by an unfinished (resumable) session. A withdrawn participant's
    slot is therefore offered again, so the square fills row by row.

    Parameters
    ----------
    completed_slots : list of int
        Slots of completed sessions.
    held_slots : list of int
        Slots of sessions started and not completed (interrupted; they may resume).

    Returns
    -------
    int

    Examples
    --------
    >>> next_slot([0, 1, 3], [4])
    2
    """
    taken = set(completed_slots) | set(held_slots)
    slot = 0
    while slot in taken:
        slot += 1
    return slot
