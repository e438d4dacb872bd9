"""Plotly figures of a run: goal success vs system probes, per-subgoal training success, probes by
phase, SHD over iterations, the ranking's ECE bars, and the overlay of several runs. Pure functions
from event dicts / data frames to figures (testable without Streamlit)."""

from __future__ import annotations

from typing import Sequence

import plotly.graph_objects as go

from app.views import snapshot as S
from app.views.colors import PHASE_COLORS, ROLE_COLORS, rule_color

FIG_HEIGHT = 300
# No plotly template: Streamlit's theme styles the charts, and building a template costs ~0.3 s per figure.
LEGEND_BELOW = dict(orientation="h", yanchor="top", y=-0.3, xanchor="left", x=0, font=dict(size=11))
"""Legends go under the x axis: above the plot they would wrap into the title once there are many
entries (plotly grows the bottom margin to fit them)."""
_LAYOUT = dict(height=FIG_HEIGHT, margin=dict(l=10, r=10, t=36, b=10), legend=LEGEND_BELOW,
               font=dict(family="Source Sans Pro, sans-serif", size=12), hovermode="x unified")


def _fig(title: str, x_title: str, y_title: str) -> go.Figure:
    fig = go.Figure()
    fig.update_layout(title=dict(text=title, font=dict(size=14), x=0, xanchor="left"), **_LAYOUT)
    fig.update_xaxes(title_text=x_title, showgrid=True, gridcolor="#eef0f3", zeroline=False)
    fig.update_yaxes(title_text=y_title, showgrid=True, gridcolor="#eef0f3", zeroline=False)
    return fig


def _cursor(fig: go.Figure, x: float | None) -> None:
    if x is not None:
        fig.add_vline(x=x, line=dict(color="#9AA5B1", width=1, dash="dot"))


def goal_success_figure(events: Sequence[dict], rule: str, upto: int, curve=None,
                        others: Sequence[tuple[str, str, Sequence[tuple[int, float]]]] = ()) -> go.Figure:
    """Final-goal success vs system probes; ``others`` = (label, rule, points) drawn dimmed."""
    fig = _fig("Final-goal success vs system probes", "system probes", "success ratio")
    for label, other_rule, pts in others:
        if pts:
            fig.add_trace(go.Scatter(x=[p for p, _ in pts], y=[s for _, s in pts], name=label, mode="lines",
                                     line=dict(color=rule_color(other_rule), width=1.5), opacity=0.35))
    pts = S.goal_success_points(events)
    if curve is not None and len(curve) and {"probes", "success"} <= set(curve.columns):
        pts = list(zip(curve["probes"].astype(int), curve["success"].astype(float)))
    color = rule_color(rule)
    fig.add_trace(go.Scatter(x=[p for p, _ in pts], y=[s for _, s in pts], name=f"this run ({rule})",
                             mode="lines+markers", line=dict(color=color, width=3), marker=dict(size=6)))
    now = events[upto]["probes"] if 0 <= upto < len(events) else None
    _cursor(fig, now)
    fig.add_hline(y=S.SUCCESS_TARGET, line=dict(color="#C0C6CF", width=1, dash="dash"),
                  annotation_text="0.5", annotation_position="bottom right")
    fig.update_yaxes(range=[-0.03, 1.03])
    fig.update_xaxes(rangemode="tozero")
    return fig


def training_figure(events: Sequence[dict]) -> go.Figure:
    """Training success of every subgoal at each iteration it was trained (accepted ones filled)."""
    fig = _fig("Per-subgoal training success", "system probes", "success ratio")
    rows = S.training_points(events)
    by: dict[str, list[dict]] = {}
    for r in rows:
        by.setdefault(r["subgoal"], []).append(r)
    for name, rs in by.items():
        fig.add_trace(go.Scatter(
            x=[r["probes"] for r in rs], y=[r["success"] for r in rs], name=name, mode="lines+markers",
            marker=dict(size=9, symbol=["circle" if r["accepted"] else "circle-open" for r in rs]),
            hovertemplate=f"{name}: %{{y:.2f}} (iteration %{{customdata}})<extra></extra>",
            customdata=[r["iteration"] for r in rs]))
    fig.add_hline(y=S.SUCCESS_TARGET, line=dict(color="#C0C6CF", width=1, dash="dash"))
    fig.update_yaxes(range=[-0.03, 1.03])
    return fig


def phase_figure(events: Sequence[dict], upto: int) -> go.Figure:
    """Cumulative system probes by phase (stacked), against the event index."""
    fig = _fig("System probes by phase", "event", "system probes (cumulative)")
    rows = S.phase_points(events)
    for phase in S.PHASES:
        fig.add_trace(go.Scatter(x=[r["event"] for r in rows], y=[r[phase] for r in rows], name=phase,
                                 stackgroup="probes", mode="lines", line=dict(width=0.5, color=PHASE_COLORS[phase])))
    _cursor(fig, upto if upto >= 0 else None)
    return fig


def shd_figure(events: Sequence[dict], upto: int) -> go.Figure:
    """SHD of the estimate against the true graph and the discoverable-parent graph."""
    fig = _fig("Graph error (SHD = missing + extra edges)", "iteration", "SHD")
    rows = S.shd_points(events)
    xs = [r["iteration"] for r in rows]
    fig.add_trace(go.Scatter(x=xs, y=[r["shd_true"] for r in rows], name="vs true graph", mode="lines+markers",
                             line=dict(color="#2E4057", width=2.5)))
    fig.add_trace(go.Scatter(x=xs, y=[r["shd_discoverable"] for r in rows], name="vs discoverable parents",
                             mode="lines+markers", line=dict(color="#3A86FF", width=2, dash="dash")))
    if 0 <= upto < len(events):
        _cursor(fig, events[upto].get("iteration"))
    # Iterations and edge counts are whole numbers: integer ticks only (never "iteration 0.5").
    span = max([int(x) for x in xs if x is not None] or [1])
    fig.update_xaxes(tickformat="d", dtick=max(1, -(-span // 10)))
    top = max([r[k] for r in rows for k in ("shd_true", "shd_discoverable") if r.get(k) is not None] or [1])
    fig.update_yaxes(rangemode="tozero", tickformat="d", dtick=max(1, -(-int(top) // 6)))
    return fig


def ranking_figure(choice: dict) -> go.Figure:
    """ECE ± standard error per candidate of one InterventionChosen event, the chosen one highlighted."""
    cands = list(choice.get("candidates") or [])
    chosen = choice.get("chosen")
    names = [str(c.get("subgoal")) for c in cands]
    ece = [float(c.get("ece") or 0.0) for c in cands]
    se = [float(c.get("ece_se") or 0.0) for c in cands]
    colors = [ROLE_COLORS["intervened"] if n == chosen else "#AEB6BF" for n in names]
    fig = go.Figure(go.Bar(x=ece, y=names, orientation="h", marker_color=colors,
                           error_x=dict(type="data", array=se, visible=True, color="#4A4A4A", thickness=1.2),
                           hovertemplate="%{y}: ECE %{x:.3f}<extra></extra>"))
    fig.update_layout(**{**_LAYOUT, "height": max(140, 34 * len(names) + 70), "hovermode": "closest"},
                      title=dict(text="Expected causal effect on the goal (± s.e.)", font=dict(size=14), x=0))
    fig.update_xaxes(title_text="ECE", rangemode="tozero", gridcolor="#eef0f3")
    fig.update_yaxes(autorange="reversed")
    return fig
