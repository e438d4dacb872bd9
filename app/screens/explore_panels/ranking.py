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
UNDEFINED = "—"
"""A score the decision did not have (ECE before the goal is in the data, or a rule that scores no
ECE): shown as a dash, never as "None" or as a made-up 0."""


def score_text(v, digits: int = 3) -> str:
    """A score cell: ``digits`` decimals, or the dash where the event has no number."""
    x = _num(v)
    return UNDEFINED if x is None else f"{x:.{digits}f}"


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
        else:  # an event recorded without f: g + h is the sum of g and h
            g, hh = _num(c.get("g")), _num(c.get("h"))
            h = _cost(hh, False)
            f = _cost(g + hh, False) if g is not None and hh is not None else ""
        subset = c.get("subset")
        mark = "★" if name == chosen else ""
        if name == rule_pick and rule_pick != chosen:
            mark = "rule"
        rows.append({"": mark, "candidate": name, "ECE": score_text(c.get("ece")), "± se": score_text(c.get("ece_se")),
                     "g": score_text(c.get("g"), 0), "h": h, "g + h": f,
                     "subset": "{" + ", ".join(map(str, subset)) + "}" if subset else "",
                     "score": score_text(c.get("score"))})
    rows.sort(key=lambda r: r["candidate"] != chosen)  # the chosen row first, the rest in rule order
    return rows


def headline(choice: dict, rule: str, iteration) -> str:
    """Who chose what: the rule, or the user (then what the rule would have chosen, same or not)."""
    chosen = choice.get("chosen")
    it = choice.get("iteration", iteration)
    rule = choice.get("rule", rule)
    if choice.get("chosen_by") == "user":
        pick = choice.get("rule_pick")
        if pick in (None, ""):
            return f"**You** chose **{chosen}** at iteration {it}."
        if pick == chosen:
            return f"**You** chose **{chosen}** at iteration {it}, as rule **{rule}** would have."
        return f"**You** chose **{chosen}** at iteration {it}; rule **{rule}** would have chosen **{pick}**."
    return f"Rule **{rule}** chose **{chosen}** at iteration {it}."


def deciding_rule(tie_break: str | None) -> str:
    """The part of the engine's tie-break text that names what decided a choice made without ECE."""
    text = (tie_break or "").strip()
    if "fell back to " in text:
        text = text.split("fell back to ", 1)[1]
        return text.split(":", 1)[0].strip()
    return text.split(" → ", 1)[0].strip() or "of the rule"


def ece_note(choice: dict) -> str | None:
    """One sentence on what the ECE column means for this choice; it never contradicts the cells.

    Blind choice: the goal is not yet in the data, so ECE is undefined (the engine says so with
    ``ece_defined`` false). A rule that scores no ECE (random) leaves the cells empty too. "ECE 0"
    is said only when every candidate's recorded ECE is the number 0."""
    cands = choice.get("candidates") or []
    if not cands:
        return None
    eces = [_num(c.get("ece")) for c in cands]
    if choice.get("ece_defined") is False:
        return ("Blind choice: the goal has not appeared in the data yet, so ECE is undefined; the tie-break "
                f"({deciding_rule(choice.get('tie_break'))}) decided.")
    if all(e is None for e in eces):
        return (f"Rule {choice.get('rule', '')} scores no ECE: it decides without it "
                f"({deciding_rule(choice.get('tie_break'))}).")
    if all(e == 0.0 for e in eces):
        return ("Every candidate has ECE 0 here: no single one is known to raise the goal's chance yet. The rule "
                "decides by path costs g + h and the tie-break.")
    return None


def render(choice: dict | None, rule: str, iteration, ranked: dict | None = None) -> None:
    """The ranking behind ``choice``. A choice that follows a hybrid plan ranks nothing itself; ``ranked``
    (the latest choice that did rank) is then shown, saying which subset it chose."""
    st.markdown("##### Why this intervention?")
    st.markdown(f'<div class="hrc-explain">{md_bold(EXPLAIN["intervention"])} {md_bold(EXPLAIN["ece"])}</div>',
                unsafe_allow_html=True)
    if choice is None:
        st.info("No intervention chosen yet: the first iteration intervenes on nothing (random actions only) "
                "to find the root subgoals. Step on to see the first ranking.")
        return
    shown = choice
    if not choice.get("candidates") and ranked is not None and ranked.get("candidates"):
        shown = ranked
    df = pd.DataFrame(candidate_rows(shown))
    st.markdown(headline(choice, rule, iteration))
    if shown is not choice:
        subset = ", ".join([str(shown.get("chosen"))] + [str(p) for p in shown.get("plan") or []
                                                          if p != shown.get("chosen")])
        st.caption(f"This choice ranked nothing: {choice.get('chosen')} is the next member of the subset "
                   f"{{{subset}}} that the rule chose at iteration {shown.get('iteration')}. That ranking:")
    if len(df):
        # Plain dataframe + column formats (a pandas Styler costs ~0.4 s to import on a cold start).
        df = df.drop(columns=[c for c in ("score", "subset") if df[c].isin(("", UNDEFINED)).all()])
        text = st.column_config.TextColumn
        st.dataframe(df, hide_index=True, width="stretch", key="ex_ranking_table",
                     column_config={"": text(width=40, help="★ the chosen candidate; rule: the rule's own pick"),
                                    "ECE": text(help=f"expected causal effect on the goal ({UNDEFINED}: undefined)"),
                                    "± se": text(help="standard error of the ECE estimate"),
                                    "g": text(help="cost of making the candidate controllable"),
                                    "h": text(help="estimated path cost from the candidate to the goal, as the "
                                                   "decision used it (∞: no estimated path)"),
                                    "g + h": text(help="the f = g + h the decision used (∞: no path)"),
                                    "score": text(help="the rule's score of the candidate")})
    note = ece_note(shown)
    if note:
        st.markdown(f'<div class="hrc-explain">{note}</div>', unsafe_allow_html=True)
    tie = choice.get("tie_break")
    if tie:
        st.markdown(f'<div class="hrc-tie"><b>Tie-break:</b> {tie}</div>', unsafe_allow_html=True)
    if len(df) and any((_num(c.get("ece")) or 0.0) > 0 for c in shown.get("candidates") or []):
        st.plotly_chart(C.ranking_figure(shown), key="ex_ranking_fig", config={"displayModeBar": False})
