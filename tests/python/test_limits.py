"""Fields past the depth and node limits are refused when they are built, in constant time per
operation, with a message naming the limit; shared operands stay shared."""

import time

import numpy as np
import pytest

import isotrace


def test_nesting_past_the_depth_limit_is_refused_at_the_operation_that_crosses_it():
    f = isotrace.Field.sphere(1.0)
    ball = isotrace.Field.sphere(0.5).translate((1.0, 0.0, 0.0))  # two levels: a transform over a sphere
    unions = 0
    start = time.perf_counter()
    with pytest.raises(isotrace.Error, match=r"nests 1001 levels deep.*at most 1000"):
        while True:
            f = f.union(ball, smooth=0.1)
            unions += 1
    assert unions == 998  # depth 2 + 998 = 1000, the next one crosses
    assert time.perf_counter() - start < 5.0
    # the deepest field allowed evaluates (the evaluators recurse once per level)
    values = f.values(np.array([[0.0, 0.0, 0.0], [5.0, 0.0, 0.0]]))
    assert values[0] < 0.0 < values[1]


def test_a_field_that_doubles_its_shared_operand_is_refused_past_the_node_limit():
    f = isotrace.Field.sphere(1.0)
    doublings = 0
    with pytest.raises(isotrace.Error, match=r"has 16383 nodes once each shared node is counted"):
        while True:
            f = f | f
            doublings += 1
    assert doublings == 12  # 2^13 - 1 nodes fit; 2^14 - 1 would pass 10,000
    # twelve doublings: 4,096 uses of one sphere, still the sphere's values
    p = np.array([[0.25, 0.5, 0.0], [2.0, 0.0, 0.0]])
    np.testing.assert_array_equal(f.values(p), isotrace.Field.sphere(1.0).values(p))
