"""The candidate pairs by direction (curveplan.tangents) against brute force: every direction a corner is
tangent in falls in a bucket the corner is a member of, and a band holds every pair of its bucket."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from curveplan import tangents
from curveplan.tangents import band_pairs, direction_bucket, direction_groups, turn_share


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.02, 1.5))
def test_every_tangent_direction_lies_in_a_bucket_of_its_corner(seed, turn) -> None:
    """Corners of random orientation and turn angle, directions drawn where the cross-product test (both
    ring neighbours on one side of the line) holds: the corner is in the group of each one's bucket."""
    rng = np.random.default_rng(seed)
    m = 40
    nodes = rng.uniform(0, 10, (m, 2))
    heading = rng.uniform(0, 2 * math.pi, m)
    turns = np.full(m, turn)
    before = nodes - np.column_stack([np.cos(heading), np.sin(heading)])
    after = nodes + np.column_stack([np.cos(heading + turns), np.sin(heading + turns)])
    share = turn_share(nodes, before, after)
    np.testing.assert_allclose(share, turn / math.pi, rtol=1e-9)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(tangents, "DIRECTION_GAIN", 1e300)  # (buckets whatever they cost)
        groups = direction_groups(nodes, before, after, share, 15.0)
    assert groups[0][1] >= 0
    buckets = groups[0][2]
    member = np.zeros((buckets, m), dtype=bool)
    for group, bucket, _ in groups:
        member[bucket, group] = True
    angle = rng.uniform(0, 2 * math.pi, 4000)
    d = np.column_stack([np.cos(angle), np.sin(angle)])
    for k in range(m):
        b, a = before[k] - nodes[k], after[k] - nodes[k]
        tangent = (d[:, 0] * b[1] - d[:, 1] * b[0]) * (d[:, 0] * a[1] - d[:, 1] * a[0]) >= 0.0
        assume(tangent.any())
        at = direction_bucket(d[tangent, 0], d[tangent, 1], buckets)
        assert member[at, k].all()


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([16, 32, 64]), st.floats(1.0, 20.0))
def test_a_band_holds_every_pair_of_its_bucket_within_the_length(seed, buckets, reach) -> None:
    """Every pair a < b whose direction is in the bucket and which passes the ellipse test comes out of the
    band's enumeration (which may give others too, each once)."""
    rng = np.random.default_rng(seed)
    m = 60
    x, y = rng.uniform(0, 10, m), rng.uniform(0, 10, m)
    start, goal = np.array([0.0, 0.0]), np.array([10.0, 10.0])
    ds, dg = np.hypot(x - start[0], y - start[1]), np.hypot(x - goal[0], y - goal[1])
    reach = max(reach, 14.2)
    bucket = int(rng.integers(buckets))
    got = [(int(a), int(b)) for a_, b_, _, _ in band_pairs(x, y, ds, dg, reach, math.inf, bucket, buckets)
           for a, b in zip(a_, b_)]
    assert len(got) == len(set(got)) and all(a < b for a, b in got)
    want = set()
    for a, b in itertools.combinations(range(m), 2):
        dx, dy = x[b] - x[a], y[b] - y[a]
        f = math.hypot(dx, dy) + min(ds[a] + dg[b], ds[b] + dg[a])
        if f <= reach and direction_bucket(np.array([dx]), np.array([dy]), buckets)[0] == bucket:
            want.add((a, b))
    assert want <= set(got)
