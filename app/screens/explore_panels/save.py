"""The "Save and export" panel of Explore: events, curve, estimated graph and the run folder."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pandas as pd
import streamlit as st

from app.runs import LoadedRun, estimated_graph_json, events_jsonl, run_to_zip, slug, zip_directory
from app.screens.explore_panels.state import K_ERROR, RunView
from app.views.snapshot import Snapshot, goal_success_points


def render(view: RunView, snap: Snapshot, recorded: LoadedRun | None) -> None:
    """``recorded`` is the recorded run shown (zipped as it is) when the view is not live."""
    with st.expander("Save and export", icon=":material/save:", expanded=False):
        c1, c2, c3, c4 = st.columns(4)
        c1.download_button("Events (JSONL)", events_jsonl(view.events), file_name="events.jsonl",
                           mime="application/jsonl", key="dl_events", on_click="ignore")
        curve = view.curve if view.curve is not None and len(view.curve) else pd.DataFrame(
            [{"probes": p, "success": s} for p, s in goal_success_points(view.events)])
        c2.download_button("Curve (CSV)", curve.to_csv(index=False), file_name="curve.csv", mime="text/csv",
                           key="dl_curve", on_click="ignore")
        if view.true_graph is not None:
            c3.download_button("Estimated graph (JSON)", estimated_graph_json(view.true_graph, snap.edges),
                               file_name="estimated_graph.json", mime="application/json", key="dl_graph",
                               on_click="ignore")
        if view.live is None:
            c4.download_button("Run folder (.zip)", run_to_zip(recorded),
                               file_name=f"{slug(view.name)}.zip", mime="application/zip", key="dl_run",
                               on_click="ignore")
        elif not view.live.running:
            if c4.button("Prepare run folder (.zip)", key="btn_save_live"):
                try:
                    with tempfile.TemporaryDirectory(prefix="hrc-save-") as tmp:  # removed once zipped
                        out = Path(tmp) / "live-run"
                        view.live.save(out)
                        st.session_state["explore_saved_zip"] = zip_directory(out)
                except Exception as e:  # saving is the engine's job; report its message
                    st.session_state[K_ERROR] = f"Could not save the run: {e}"
            if st.session_state.get("explore_saved_zip"):
                c4.download_button("Download run folder", st.session_state["explore_saved_zip"],
                                   file_name="live-run.zip", mime="application/zip", key="dl_live",
                                   on_click="ignore")
