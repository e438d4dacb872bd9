"""The "Why this intervention?" panel: the candidates of one InterventionChosen event with the
numbers the decision used.

The table shows each candidate's h and f = g + h exactly as the engine recorded them for the
decision (the event's ``h`` and ``f``; JSON null with ``has_path`` false means no estimated path,
drawn ∞). Runs recorded before the engine wrote ``f`` show g + h summed here, as they always did.
"""

from __future__ import annotations

import math

import pandas as pd
import streamlit as st

from app.screens.explore_panels.graph import md_bold
from app.views import curves as C
from app.views.style import EXPLAIN

INFINITY = "∞"


def _num(v) -> float | None:
    if v is None or isinstance(v, bool):
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x


def _cost(v, no_path: bool) -> str:
    """A path cost as text: an integer, or ∞ where the decision saw no path."""
    x = _num(v)
    if x is None or math.isinf(x):
        return INFINITY if (no_path or x is not None) else ""
    return f"{x:.0f}"


def candidate_rows(choice: dict) -> list[dict]:
    """One row per candidate, chosen first: ECE ± se, g, and the h and g + h the decision used."""
    chosen = choice.get("chosen")
    rule_pick = choice.get("rule_pick") or chosen
    rows = []
    for c in choice.get("candidates") or []:
        name = c.get("subgoal")
        recorded_f = "f" in c
        no_path = c.get("has_path") is False
        if recorded_f:
            h, f = _cost(c.get("h"), no_path), _cost(c.get("f"), no_path)
        else:  # a run recorded before the engine wrote f: g + h as the old table summed it
            g, hh = _num(c.get("g")), _num(c.get("h"))
            h = _cost(hh, False)
            f = _cost(g + hh, False) if g is not None and hh is not None else ""
        subset = c.get("subset")
        mark = "★" if name == chosen else ""
        if name == rule_pick and rule_pick != chosen:
            mark = "rule"
        rows.append({"": mark, "candidate": name, "ECE": _num(c.get("ece")), "± se": _num(c.get("ece_se")),
                     "g": _num(c.get("g")), "h": h, "g + h": f,
                     "subset": "{" + ", ".join(map(str, subset)) + "}" if subset else "",
                     "score": _num(c.get("score"))})
    rows.sort(key=lambda r: r["candidate"] != chosen)  # the chosen row first, the rest in rule order
    return rows


def headline(choice: dict, rule: str, iteration) -> str:
    chosen = choice.get("chosen")
    it = choice.get("iteration", iteration)
    if choice.get("chosen_by") == "user" and choice.get("rule_pick") not in (None, "", chosen):
        return (f"**You** chose **{chosen}** at iteration {it}; rule **{choice.get('rule', rule)}** "
                f"would have chosen **{choice.get('rule_pick')}**.")
    return f"Rule **{choice.get('rule', rule)}** chose **{chosen}** at iteration {it}."


def render(choice: dict | None, rule: str, iteration) -> None:
    st.markdown("##### Why this intervention?")
    st.markdown(f'<div class="hrc-explain">{md_bold(EXPLAIN["intervention"])} {md_bold(EXPLAIN["ece"])}</div>',
                unsafe_allow_html=True)
    if choice is None:
        st.info("No intervention chosen yet: the first iteration intervenes on nothing (random actions only) "
                "to find the root subgoals. Step on to see the first ranking.")
        return
    df = pd.DataFrame(candidate_rows(choice))
    st.markdown(headline(choice, rule, iteration))
    if len(df):
        # Plain dataframe + column formats (a pandas Styler costs ~0.4 s to import on a cold start).
        df = df.drop(columns=[c for c in ("score", "subset") if df[c].isna().all() or (df[c] == "").all()])
        num, text = st.column_config.NumberColumn, st.column_config.TextColumn
        st.dataframe(df, hide_index=True, width="stretch", key="ex_ranking_table",
                     column_config={"": text(width=40, help="★ the chosen candidate; rule: the rule's own pick"),
                                    "ECE": num(format="%.3f"), "± se": num(format="%.3f"),
                                    "g": num(format="%.0f"),
                                    "h": text(help="estimated path cost from the candidate to the goal, as the "
                                                   "decision used it (∞: no estimated path)"),
                                    "g + h": text(help="the f = g + h the decision used (∞: no path)"),
                                    "score": num(format="%.3f")})
    tie = choice.get("tie_break")
    if tie:
        st.markdown(f'<div class="hrc-tie"><b>Tie-break:</b> {tie}</div>', unsafe_allow_html=True)
    if len(df) and any(float(c.get("ece") or 0) > 0 for c in choice.get("candidates") or []):
        st.plotly_chart(C.ranking_figure(choice), key="ex_ranking_fig", config={"displayModeBar": False})
    elif len(df):
        st.markdown('<div class="hrc-explain">Every candidate has ECE 0 here: the goal is not yet connected to '
                    "the estimated graph, so no intervention is known to raise its chance. The rule falls back "
                    "to path costs g + h and the tie-break.</div>", unsafe_allow_html=True)
