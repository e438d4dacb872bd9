"""Drive an engine while recording its run directory (``hrc run``, the benchmarks).

DIR/events.jsonl and DIR/curve.csv grow as the run happens (hrc.engine.runs.RunWriter);
DIR/summary.json is rewritten after every evaluation; DIR/checkpoint/ is saved at the end
of every iteration and when the run stops (finished, probe limit, Ctrl-C).

Resuming: the checkpoint is loaded (and validated) first; events.jsonl and curve.csv are
then rewritten from the checkpoint's own event log, so lines written after the last
checkpoint (which the resumed run will produce again, identically) are not duplicated.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

import pandas as pd

from hrc.engine.engine import HRCEngine
from hrc.engine.events import Evaluated, Event, GraphUpdated, InterventionChosen
from hrc.engine.runs import CHECKPOINT_DIR, CURVE_FILE, EVENTS_FILE, RunWriter, curve_summary, dumps

CURVE_EXTRA = ("reference_probes", "eval_probes", "iteration")


def curve_row(ev: Evaluated) -> dict:
    return {"probes": ev.probes, "training_probes": ev.training_probes, "success": ev.success,
            "reference_probes": ev.reference_probes, "eval_probes": ev.eval_probes, "iteration": ev.iteration}


def run_summary(engine: HRCEngine) -> dict:
    """summary.json: probes to first success ≥ 0.5, final success, totals, SHD, config."""
    rows = [curve_row(e) for e in engine.events if isinstance(e, Evaluated)]
    curve = pd.DataFrame(rows, columns=["probes", "training_probes", "success", *CURVE_EXTRA])
    out = curve_summary(curve)
    hit = curve.index[curve["success"] >= out["threshold"]] if len(curve) else []
    out["reference_probes_to_success"] = int(curve.loc[hit[0], "reference_probes"]) if len(hit) else None
    last_graph = next((e for e in reversed(engine.events) if isinstance(e, GraphUpdated)), None)
    out.update({
        "env": engine.config.env, "goal": engine.names[engine.goal], "rule": engine.config.rule,
        "discovery": engine.config.discovery, "seed": engine.config.seed,
        "finished": engine.finished, "finish_reason": engine.finish_reason,
        "iterations": engine.iteration, "probes_by_phase": dict(engine.probes),
        "training_probes": engine.training_probes, "reference_probes": engine.reference_probes,
        "wall_seconds": round(engine.wall, 2),
        "subgoals_trained": list(engine.trained_order),
        "intervention_order": [engine.names[i] for i in engine.intervened],
        "shd_true": last_graph.shd_true if last_graph else None,
        "shd_discoverable": last_graph.shd_discoverable if last_graph else None,
        "config": engine.config.to_dict(),
    })
    return out


def _rewrite_from_checkpoint(directory: Path, engine: HRCEngine) -> None:
    """Replace events.jsonl / curve.csv by what the checkpoint's event log says (atomic renames)."""
    ev_tmp, cv_tmp = directory / (EVENTS_FILE + ".tmp"), directory / (CURVE_FILE + ".tmp")
    ev_tmp.write_text("".join(dumps(e.to_dict()) + "\n" for e in engine.events), encoding="utf-8")
    rows = [curve_row(e) for e in engine.events if isinstance(e, Evaluated)]
    cols = ["probes", "training_probes", "success", *CURVE_EXTRA]
    pd.DataFrame(rows, columns=cols).to_csv(cv_tmp, index=False, lineterminator="\n")
    os.replace(ev_tmp, directory / EVENTS_FILE)
    os.replace(cv_tmp, directory / CURVE_FILE)


def record_run(engine: HRCEngine, directory: str | Path, *, resume: bool = False,
               max_probes: int | None = None, progress: bool = True,
               on_event: Callable[[Event], None] | None = None) -> dict:
    """Run ``engine`` to its end (or ``max_probes`` total probes) writing ``directory``; returns the summary."""
    directory = Path(directory)
    if resume:
        _rewrite_from_checkpoint(directory, engine)
    writer = RunWriter(directory, extra_columns=CURVE_EXTRA, resume=resume)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=engine.config.budget, initial=min(engine.training_probes, engine.config.budget),
                   unit="probe", unit_scale=True, desc=f"hrc run {engine.config.rule}+{engine.config.discovery}")

    def callback(ev: Event) -> None:
        writer.event(ev)
        if isinstance(ev, Evaluated):
            row = curve_row(ev)
            writer.curve_point(row.pop("probes"), row.pop("training_probes"), row.pop("success"), **row)
            writer.write_summary(run_summary(engine))
        if bar is not None:
            bar.n = min(engine.training_probes, engine.config.budget)
            bar.set_postfix_str(f"it {ev.iteration} {ev.kind} success {engine.success:.2f}", refresh=True)
        if engine.phase == "choose" and not isinstance(ev, InterventionChosen):
            engine.save(directory / CHECKPOINT_DIR)  # end of an iteration
        if on_event is not None:
            on_event(ev)

    try:
        engine.run("end", max_probes=max_probes, callback=callback)
    finally:
        engine.save(directory / CHECKPOINT_DIR)
        summary = run_summary(engine)
        writer.write_summary(summary)
        writer.close()
        if bar is not None:
            bar.close()
    return summary
