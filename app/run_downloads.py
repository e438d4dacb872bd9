"""Runs as files for download: run folders and loaded runs as zips, events as JSON lines, estimated graphs as JSON."""

from __future__ import annotations

import io
import json
import re
import zipfile
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING

from hrc.graphs import GraphError, SubgoalGraph

if TYPE_CHECKING:
    from app.runs import LoadedRun


def zip_directory(directory: str | Path, include_checkpoint: bool = True) -> bytes:
    """Zip a run folder (its name as the top folder) for download."""
    d = Path(directory)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(d.rglob("*")):
            if path.name == ".lock":
                continue  # the writer's lock file (hrc.engine.locks) is not run data
            if path.is_file() and (include_checkpoint or "checkpoint" not in path.relative_to(d).parts):
                zf.write(path, (PurePosixPath(d.name) / path.relative_to(d).as_posix()).as_posix())
    return buf.getvalue()


def run_to_zip(run: LoadedRun) -> bytes:
    """Zip a loaded run's three files (events, curve, summary) for download."""
    buf = io.BytesIO()
    base = PurePosixPath(slug(run.name))
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(str(base / "events.jsonl"), events_jsonl(run.events))
        zf.writestr(str(base / "curve.csv"), run.curve.to_csv(index=False) if not run.curve.empty
                    else "probes,training_probes,success\n")
        zf.writestr(str(base / "summary.json"), json.dumps(run.summary, indent=1, default=str))
    return buf.getvalue()


def events_jsonl(events: list[dict]) -> str:
    return "".join(json.dumps(e, default=str) + "\n" for e in events)


def slug(text: str, max_len: int = 60) -> str:
    """A file-name-safe form of a run or choice name (run zips, upload folders, branch folders):
    letters, digits and ``-_.`` kept, every other run of characters one ``-``, at most ``max_len``
    characters, never empty and never a dot-file."""
    keep = re.sub(r"[^\w.-]+", "-", str(text))[:max_len].strip("-.")
    return keep or "run"


def estimated_graph_json(true_graph: SubgoalGraph, edges: list[tuple[str, str]]) -> str:
    """The estimated graph as node-link JSON (the project's graph file format)."""
    try:
        g = SubgoalGraph.from_edges(true_graph.names, edges, true_graph.goal_name, true_graph.types)
        return json.dumps(g.to_dict(), indent=1)
    except GraphError:
        # An estimate can hold a cycle; keep the raw edge list then, still valid JSON.
        return json.dumps({"directed": True, "graph": {"goal": true_graph.goal_name, "note": "cyclic estimate"},
                           "nodes": [{"id": "A"}] + [{"id": n, "type": t} for n, t in
                                                     zip(true_graph.names, true_graph.types)],
                           "edges": [{"source": s, "target": t} for s, t in edges]}, indent=1)
