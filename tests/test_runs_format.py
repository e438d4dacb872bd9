"""Run directories: write/load round trip, corrupted files refused clearly, probes to success."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from hrc.engine.runs import (
    CURVE_FILE, EVENTS_FILE, SUMMARY_FILE, RunError, RunWriter, curve_summary, load_run, probes_to_success,
)


class FakeEvent:
    def to_dict(self):
        return {"kind": "Evaluated", "success": np.float32(0.5), "probes": np.int64(1200),
                "ece": float("inf"), "names": ("a", "b"), "set": {"y", "x"}}


def write_run(d, points=((0, 0, 0.0), (1000, 800, 0.25), (2000, 1500, 0.75), (3000, 2200, 1.0))):
    with RunWriter(d, extra_columns=("eval_probes",)) as w:
        w.event({"kind": "InterventionChosen", "iteration": 1, "chosen": "wood"})
        w.event(FakeEvent())
        for k, (p, t, s) in enumerate(points):
            w.curve_point(p, t, s, eval_probes=10 * k)
        w.write_summary({"config": {"rule": "hybrid", "discovery": "ssd", "seed": 3},
                         **curve_summary(pd.DataFrame(points, columns=["probes", "training_probes", "success"]))})
    return d


def test_round_trip(tmp_path):
    run = load_run(write_run(tmp_path / "r"))
    assert [e["kind"] for e in run.events] == ["InterventionChosen", "Evaluated"]
    ev = run.events[1]
    # numpy scalars became numbers, inf became null, tuples and sets lists (sets sorted)
    assert ev == {"kind": "Evaluated", "success": 0.5, "probes": 1200, "ece": None, "names": ["a", "b"],
                  "set": ["x", "y"]}
    assert list(run.curve.columns) == ["probes", "training_probes", "success", "eval_probes"]
    assert run.curve["success"].tolist() == [0.0, 0.25, 0.75, 1.0]
    assert run.summary["probes_to_success"] == 2000 and run.summary["training_probes_to_success"] == 1500
    assert run.summary["final_success"] == 1.0 and run.summary["total_probes"] == 3000
    # strict JSON on disk: any tool can read it
    for line in (tmp_path / "r" / EVENTS_FILE).read_text().splitlines():
        json.loads(line, parse_constant=lambda c: pytest.fail(f"non-standard constant {c}"))


def test_probes_to_success():
    curve = pd.DataFrame({"probes": [0, 100, 200, 300], "training_probes": [0, 50, 150, 260],
                          "success": [0.0, 0.49, 0.5, 0.2]})
    assert probes_to_success(curve) == 200                   # first row with success ≥ 0.5 (equality counts)
    assert probes_to_success(curve, x="training_probes") == 150
    assert probes_to_success(curve, threshold=0.9) is None   # never reached
    with pytest.raises(RunError, match="no column 'wall'"):
        probes_to_success(curve, x="wall")


def test_new_run_refuses_an_existing_one_and_resume_appends(tmp_path):
    d = write_run(tmp_path / "r")
    with pytest.raises(RunError, match="already holds a run"):
        RunWriter(d)
    with RunWriter(d, resume=True) as w:
        assert w.columns[-1] == "eval_probes"                 # kept from the file
        w.event({"kind": "Finished", "reason": "budget"})
        w.curve_point(4000, 3000, 1.0, eval_probes=40)
    run = load_run(d)
    assert run.events[-1]["reason"] == "budget" and run.curve["probes"].iloc[-1] == 4000


@pytest.mark.parametrize("bad, message", [
    (dict(success=1.5), "success must lie in \\[0, 1\\]"),
    (dict(probes=float("nan")), "must be a finite number"),
    (dict(probes=-1), "probes must be ≥ 0"),
    (dict(wall=3.0), "unknown curve column"),
])
def test_writer_refuses_bad_curve_points(tmp_path, bad, message):
    with RunWriter(tmp_path / "r") as w:
        with pytest.raises(RunError, match=message):
            w.curve_point(**{"probes": 1, "training_probes": 1, "success": 0.5, **bad})


def test_writer_refuses_events_without_kind(tmp_path):
    with RunWriter(tmp_path / "r") as w, pytest.raises(RunError, match="string 'kind'"):
        w.event({"iteration": 1})


CORRUPTIONS = [
    (EVENTS_FILE, '{"kind": "A"}\n{"kind": \n', "events.jsonl' line 2 is not valid JSON"),
    (EVENTS_FILE, '{"kind": "A"}\n[1, 2]\n', "line 2: an event must be a JSON object"),
    (EVENTS_FILE, '{"kind": "A", "x": NaN}\n', "non-standard JSON constant NaN"),
    (EVENTS_FILE, b'{"kind": "\xff"}\n', "not UTF-8"),
    (CURVE_FILE, "probes,success\n1,0.5\n", "lacks the column\\(s\\) training_probes"),
    (CURVE_FILE, "probes,training_probes,success\n1,1,0.5\n2,2,abc\n", "line 3: column 'success' is not a number"),
    (CURVE_FILE, "probes,training_probes,success\n1,1,1.5\n", "success must lie in \\[0, 1\\]"),
    (CURVE_FILE, "probes,training_probes,success\n5,1,0.5\n2,2,0.5\n", "must not decrease"),
    (CURVE_FILE, "probes,training_probes,success\n1,,0.5\n", "line 2: column 'training_probes' is empty"),
    (CURVE_FILE, "", "is empty"),
    (SUMMARY_FILE, "[1, 2]", "must hold a JSON object"),
    (SUMMARY_FILE, '{"a": 1', "summary.json' is not valid JSON"),
]


@pytest.mark.parametrize("name, content, message", CORRUPTIONS)
def test_corrupted_files_are_refused_with_a_clear_message(tmp_path, name, content, message):
    d = write_run(tmp_path / "r")
    path = d / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.raises(RunError, match=message):
        load_run(d)


def test_missing_pieces_are_named(tmp_path):
    with pytest.raises(RunError, match="does not exist"):
        load_run(tmp_path / "nope")
    d = write_run(tmp_path / "r")
    (d / SUMMARY_FILE).unlink()
    with pytest.raises(RunError, match="missing summary.json"):
        load_run(d)
    partial = load_run(d, allow_partial=True)                 # a live run: summary not written yet
    assert partial.summary == {} and "summary.json not written yet" in partial.notes


def test_partial_load_skips_only_a_half_written_last_line(tmp_path):
    d = write_run(tmp_path / "r")
    with open(d / EVENTS_FILE, "a") as f:
        f.write('{"kind": "SubgoalsTr')
    with pytest.raises(RunError, match="line 3 is not valid JSON"):
        load_run(d)
    run = load_run(d, allow_partial=True)
    assert len(run.events) == 2 and any("still being written" in n for n in run.notes)


def test_size_bound(tmp_path, monkeypatch):
    import hrc.engine.runs as runs
    d = write_run(tmp_path / "r")
    monkeypatch.setattr(runs, "MAX_SUMMARY_BYTES", 10)
    with pytest.raises(RunError, match="too large"):
        load_run(d)
