"""The SDI baseline on hand-made data: it learns the AND structure and is reproducible."""

import numpy as np
import pytest

from hrc.discovery import get_method
from hrc.discovery.sdi import SDI

from tests.test_discovery_ssd import and_data, or_data

FAST = dict(rounds=12, functional_steps=60, structural_steps=10)   # enough for 3 variables, ~1 s


def test_sdi_learns_and_structure():
    r = get_method("sdi", seed=0, **FAST).fit(and_data())
    assert r.edges() == [("A", "a"), ("A", "b"), ("a", "c"), ("b", "c")]
    assert r.graph.types[2] == "and"
    # the score of an SDI edge is its belief σ(γ) (> ½ by construction)
    assert 0.5 < r.edge_scores[("a", "c")] <= 1.0


def test_sdi_learns_or_structure():
    r = get_method("sdi", seed=1, **FAST).fit(or_data())
    assert r.graph.parents[2] == (0, 1) and r.graph.types[2] == "or"


def test_sdi_same_seed_same_beliefs():
    a, b = SDI(seed=5, **FAST), SDI(seed=5, **FAST)
    ra, rb = a.fit(and_data()), b.fit(and_data())
    assert np.array_equal(a.beliefs, b.beliefs)
    assert ra.edges() == rb.edges()
    # non-intervened sources never become edges, whatever their belief
    assert all(s in ("A", "a", "b") for s, _ in ra.edges())


def test_sdi_rejects_bad_settings():
    with pytest.raises(ValueError, match="rounds"):
        SDI(rounds=0)
