"""TransitionData validation and .npz files: bad input gets one clear error."""

import numpy as np
import pytest

from hrc.discovery import TransitionData, load_npz, save_npz

NAMES = ("wood", "stone")


def ok(**over):
    kw = dict(x_t=np.zeros((3, 2), np.uint8), x_next=np.array([[1, 0], [0, 1], [0, 0]], np.uint8),
              action=np.array([4, 4, 0]), intervened=frozenset(), names=NAMES)
    kw.update(over)
    return TransitionData(**kw)


def test_valid_data_is_normalised():
    d = ok(x_t=np.zeros((3, 2), bool))
    assert d.x_t.dtype == np.uint8 and len(d) == 3 and d.n == 2
    assert list(d.activations()) == [1, 1]


@pytest.mark.parametrize("over, message", [
    (dict(x_t=np.zeros((3, 3), np.uint8)), "shape"),
    (dict(x_t=np.zeros(3, np.uint8)), "2-D"),
    (dict(x_next=np.full((3, 2), 2)), "binary"),
    (dict(x_next=np.full((3, 2), 0.5)), "binary"),
    (dict(x_t=np.zeros((0, 2)), x_next=np.zeros((0, 2)), action=np.zeros(0, np.int64)), "empty"),
    (dict(action=np.zeros(2, np.int64)), "action must have shape"),
    (dict(action=np.array([0.5, 1, 2])), "integers"),
    (dict(names=("wood",)), "names given"),
    (dict(names=("wood", "wood")), "duplicate"),
    (dict(names=("A", "stone")), "action variable"),
    (dict(intervened=frozenset({5})), "out of range"),
    (dict(x_t=np.array([["a", "b"]] * 3)), "numeric"),
])
def test_bad_input_is_rejected_with_a_clear_message(over, message):
    with pytest.raises(ValueError, match=message):
        ok(**over)


def test_concat_unions_the_intervention_sets():
    a, b = ok(intervened=frozenset({0})), ok(intervened=frozenset({1}))
    c = a.concat(b)
    assert len(c) == 6 and c.intervened == frozenset({0, 1})
    with pytest.raises(ValueError, match="different subgoal names"):
        a.concat(ok(names=("x", "y")))


def test_persistence_violations_are_counted_not_rejected():
    d = ok(x_t=np.array([[1, 0], [0, 0], [0, 0]]), x_next=np.array([[0, 0], [0, 1], [0, 0]]))
    assert d.persistence_violations == 1


def test_npz_round_trip(tmp_path):
    d = ok(intervened=frozenset({1}))
    p = save_npz(d, tmp_path / "t.npz")
    e = load_npz(p)
    assert e.names == NAMES and e.intervened == frozenset({1})
    assert (e.x_next == d.x_next).all() and (e.action == d.action).all()


def test_npz_with_names_as_intervened(tmp_path):
    p = tmp_path / "t.npz"
    np.savez(p, X_t=np.zeros((2, 2)), X_next=np.eye(2), action=np.zeros(2, np.int64),
             intervened=np.array(["stone"]), names=np.array(NAMES))
    assert load_npz(p).intervened == frozenset({1})


@pytest.mark.parametrize("arrays, message", [
    (dict(X_t=np.zeros((2, 2)), X_next=np.eye(2), action=np.zeros(2, np.int64), names=np.array(NAMES)),
     "lacks array"),
    (dict(X_t=np.zeros((2, 2)), X_next=np.eye(2) * 3, action=np.zeros(2, np.int64),
          intervened=np.zeros(0, np.int64), names=np.array(NAMES)), "binary"),
    (dict(X_t=np.zeros((2, 2)), X_next=np.eye(2), action=np.zeros(2, np.int64),
          intervened=np.array(["iron"]), names=np.array(NAMES)), "not in 'names'"),
    (dict(X_t=np.zeros((2, 2)), X_next=np.eye(2), action=np.zeros(2, np.int64),
          intervened=np.zeros(0, np.int64), names=np.array([{"x": 1}, {"y": 2}], dtype=object)), "object arrays"),
])
def test_bad_npz_files(tmp_path, arrays, message):
    p = tmp_path / "bad.npz"
    np.savez(p, **arrays)
    with pytest.raises(ValueError, match=message):
        load_npz(p)


def test_missing_or_corrupt_file(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        load_npz(tmp_path / "none.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a valid .npz"):
        load_npz(tmp_path / "junk.npz")
