from collections import Counter
from itertools import permutations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hitl_study.study.counterbalance import balanced_latin_square, method_order, next_slot


@pytest.mark.parametrize("n", range(2, 7))
def test_each_condition_once_per_position_per_square(n):
    rows = balanced_latin_square(n)
    assert len(rows) == (n if n % 2 == 0 else 2 * n)
    for square in (rows[:n], rows[n:]) if n % 2 else (rows,):
        for row in square:
            assert sorted(row) == list(range(n))
        for position in range(n):
            assert sorted(row[position] for row in square) == list(range(n))


@pytest.mark.parametrize("n", range(2, 7))
def test_each_ordered_adjacent_pair_equally_often(n):
    rows = balanced_latin_square(n)
    pairs = Counter((row[i], row[i + 1]) for row in rows for i in range(n - 1))
    assert len(pairs) == n * (n - 1)  # every ordered pair occurs
    assert len(set(pairs.values())) == 1


def test_three_methods_six_participants_are_the_six_permutations():
    methods = ["cartesian", "point_and_go", "hitl_d"]
    orders = [tuple(method_order(methods, "balanced-latin-square", k)[0]) for k in range(6)]
    assert sorted(orders) == sorted(permutations(methods))
    # the seventh participant starts the square again
    assert method_order(methods, "balanced-latin-square", 6)[0] == list(orders[0])


@given(n=st.integers(2, 8), seed=st.integers(0, 2**31), k=st.integers(0, 100))
def test_random_scheme_reproducible_from_seed(n, seed, k):
    methods = [f"m{i}" for i in range(n)]
    first = method_order(methods, "random", k, seed)
    assert first == method_order(methods, "random", k, seed)
    assert sorted(first[0]) == sorted(methods)


def test_random_scheme_varies_across_participants():
    methods = ["a", "b", "c", "d"]
    orders = {tuple(method_order(methods, "random", k, 7)[0]) for k in range(20)}
    assert len(orders) > 5


def test_fixed_scheme_keeps_protocol_order():
    assert method_order(["a", "b", "c"], "fixed", 5)[0] == ["a", "b", "c"]


def test_next_slot_skips_completed_and_held_slots_and_reuses_free_ones():
    assert next_slot([], []) == 0
    assert next_slot([0, 1], [2]) == 3
    assert next_slot([0, 2], []) == 1  # slot 1 was withdrawn: offered again
