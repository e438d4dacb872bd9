"""Hidden EVs: the subgoal graph an agent can hope to recover when some subgoals are not observed.

A hidden subgoal still exists in the world and still gates its children, but the agent's EV
vector does not contain it. The best the agent can then recover is the true graph with the
hidden nodes *marginalised out*: :func:`marginalise`.

How a condition is marginalised. Every node's AND/OR condition is a monotone Boolean function
of its parents; it is written here in minimal disjunctive normal form over the *visible*
subgoals (a set of minimal "terms", each a set of subgoals that must all be on):

* a root (child of the action ``A``): the one empty term (always true);
* AND over parents P: the product of the parents' forms (every combination of one term per parent);
* OR over parents P: the union of the parents' forms;
* a visible parent p stands for itself, {{p}}; a hidden parent h is replaced by h's own
  (already marginalised) form, so chains of hidden nodes compose in topological order.

Terms that contain another term are dropped (absorption), so the form is canonical.

Decision (what the marginalised node is). A visible node's marginal parents are exactly the
variables of its minimal form (each of them can flip the condition, so each feeds the node's
mechanism: the edge set is exact). Its type:

* one term: AND over that term (e.g. an AND child of a hidden AND node: the hidden node's
  parents join the child's other parents; an OR child whose only parent is a hidden AND node
  becomes AND); the empty term makes the node a root (e.g. an AND child of a hidden root
  loses that parent; an OR child of a hidden root can always turn on: it becomes a root);
* only single-subgoal terms: OR over them (an OR child of a hidden OR node);
* anything else is an AND of ORs or an OR of ANDs, which one AND/OR node cannot express:
  an AND child of a hidden OR node with several parents, ``c = s ∧ (p1 ∨ p2)``, or an OR
  child of a hidden AND node, ``c = s ∨ (p1 ∧ p2)``. Then the node keeps its own type over
  the exact parent set (AND: a stricter condition, all of s, p1, p2; OR: a looser one, any
  of them) and the case is listed in :attr:`Marginalised.inexact` with the exact formula.
  SHD only counts edges, so SHD against the marginalised graph is exact in every case; the
  type (and what depends on it: discoverable parents, oracle models) is the approximation.

Decision (size cap): a form with more than :data:`MAX_TERMS` terms (many hidden OR nodes
feeding one AND chain) is replaced by the single term of all its variables (AND over them)
and listed as inexact; the edge set stays exact.

Marginalisation ignores timing: a hidden node still needs its own activation step, which the
child's policy must now make without seeing it. :meth:`Marginalised.notes` says so for every
node whose marginal parents pass through hidden nodes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from hrc.graphs.model import ACTION, AND, OR, GraphError, SubgoalGraph

MAX_TERMS = 4096
"""Largest minimal DNF kept exactly per node (see the module docstring)."""

Form = frozenset  # frozenset[frozenset[int]]: minimal DNF terms over full-graph indices


def _minimal(terms: Iterable[frozenset]) -> frozenset:
    """Drop every term that contains another one (absorption)."""
    ordered = sorted(set(terms), key=len)
    kept: list[frozenset] = []
    for t in ordered:
        if not any(k <= t for k in kept):
            kept.append(t)
    return frozenset(kept)


def _product(forms: Sequence[frozenset]) -> frozenset | None:
    """AND of forms; None when the result would exceed MAX_TERMS."""
    acc: frozenset = frozenset([frozenset()])
    for f in forms:
        if len(acc) * len(f) > MAX_TERMS * 4:
            return None
        acc = _minimal(a | b for a in acc for b in f)
        if len(acc) > MAX_TERMS:
            return None
    return acc


def formula(form: frozenset, names: Sequence[str]) -> str:
    """A minimal DNF as text, e.g. ``stone ∧ (wood ∨ coal)`` is written ``(stone ∧ wood) ∨ (stone ∧ coal)``."""
    if frozenset() in form:
        return "true (a child of A)"
    parts = []
    for t in sorted(form, key=lambda t: (len(t), sorted(names[i] for i in t))):
        inner = " ∧ ".join(sorted(names[i] for i in t))
        parts.append(inner if len(t) == 1 or len(form) == 1 else f"({inner})")
    return " ∨ ".join(parts)


@dataclass(frozen=True)
class Marginalised:
    """The full truth, the hidden subgoals and the graph over the visible ones.

    Attributes:
        graph: the marginalised graph over the visible subgoals (EV order kept; same goal).
        full: the full true graph.
        hidden: names of the hidden subgoals (full-graph order).
        visible: full-graph indices of the visible subgoals, in EV order.
        inexact: visible node name -> sentence, where one AND/OR node cannot express the
            marginal condition exactly (see the module docstring).
        via: marginalised edge (source, target) names -> the hidden subgoals it passes through.
        forms: visible node name -> its exact marginal condition as text.
        makes_hidden: visible node name -> the hidden subgoals between it and its marginal
            parents (hidden-only paths): its policy has to make them without seeing them.
    """

    graph: SubgoalGraph
    full: SubgoalGraph
    hidden: tuple[str, ...]
    visible: tuple[int, ...]
    inexact: dict[str, str] = field(default_factory=dict)
    via: dict[tuple[str, str], tuple[str, ...]] = field(default_factory=dict)
    forms: dict[str, str] = field(default_factory=dict)
    makes_hidden: dict[str, tuple[str, ...]] = field(default_factory=dict)

    @property
    def marginal_edges(self) -> list[tuple[str, str]]:
        """Edges of the marginalised graph (``A`` edges included) that the full truth does not have."""
        full = set(self.full.edge_names(include_action=True))
        return sorted(e for e in self.graph.edge_names(include_action=True) if e not in full)

    @property
    def lost_edges(self) -> list[tuple[str, str]]:
        """Edges of the full truth that touch a hidden subgoal: no method can discover them."""
        hid = set(self.hidden)
        return sorted(e for e in self.full.edge_names(include_action=True) if e[0] in hid or e[1] in hid)

    def notes(self) -> list[str]:
        """Plain sentences for the events and the app: what the hidden subgoals cost the agent."""
        if not self.hidden:
            return []
        lost = [f"{a}→{b}" for a, b in self.lost_edges]
        shown = ", ".join(lost[:8]) + (f", … ({len(lost) - 8} more)" if len(lost) > 8 else "")
        out = [f"hidden from the agent: {', '.join(self.hidden)}; "
               f"{len(lost)} true edge(s) touch them and cannot be discovered ({shown})"]
        for name in sorted(self.makes_hidden):
            out.append(self.policy_note(name))
        for name in sorted(self.inexact):
            out.append(self.inexact[name])
        return out

    def policy_note(self, name: str) -> str:
        """Why a visible subgoal may stay uncontrollable: the hidden subgoals its policy must make unseen."""
        hs = ", ".join(self.makes_hidden[name])
        return (f"{name}: its policy must also make hidden {hs} without seeing it (marginal condition "
                f"{self.forms[name]}); it may stay uncontrollable")

    def to_dict(self) -> dict:
        return {"hidden": list(self.hidden), "graph": self.graph.to_dict(),
                "marginal_edges": [list(e) for e in self.marginal_edges],
                "lost_edges": [list(e) for e in self.lost_edges],
                "inexact": dict(self.inexact), "notes": self.notes()}


def marginalise(graph: SubgoalGraph, hidden: Iterable[str | int]) -> Marginalised:
    """The subgoal graph with the ``hidden`` subgoals marginalised out (module docstring).

    Raises GraphError for an unknown name or when the final goal is among ``hidden``.
    """
    hid: set[int] = set()
    for h in hidden:
        i = graph.index(h) if isinstance(h, str) else int(h)
        if not 0 <= i < graph.n:
            raise GraphError(f"hidden subgoal index {i} is out of range (0..{graph.n - 1})")
        hid.add(i)
    if graph.goal in hid:
        raise GraphError(f"the final goal {graph.goal_name!r} cannot be hidden (the agent must see what it is trained for)")
    names = graph.names
    rep: dict[int, frozenset] = {}      # what a node stands for in its children's forms
    cond: dict[int, frozenset] = {}     # each node's own marginal condition
    capped: set[int] = set()
    for i in graph.topological_order:
        ps = graph.parents[i]
        parts = [rep[p] for p in ps]
        if not ps:
            form: frozenset | None = frozenset([frozenset()])
        elif graph.types[i] == AND:
            form = _product(parts)
        else:
            form = _minimal(t for f in parts for t in f)
            if len(form) > MAX_TERMS:
                form = None
        if form is None:  # too many terms: AND over every variable (see MAX_TERMS)
            form = frozenset([frozenset(v for f in parts for t in f for v in t)])
            capped.add(i)
        elif any(p in capped for p in ps if p in hid):
            capped.add(i)  # built on an approximated hidden parent
        cond[i] = form
        rep[i] = cond[i] if i in hid else frozenset([frozenset([i])])
    visible = tuple(i for i in range(graph.n) if i not in hid)
    new_index = {v: k for k, v in enumerate(visible)}
    types, parents, inexact, forms = [], [], {}, {}
    for v in visible:
        form = cond[v]
        variables = sorted({x for t in form for x in t})
        forms[names[v]] = formula(form, names)
        own = graph.types[v]
        if frozenset() in form:
            t, ps = own, []
        elif len(form) == 1:
            t, ps = (own if len(variables) == 1 else AND), variables
        elif all(len(term) == 1 for term in form):
            t, ps = OR, variables
        else:
            t, ps = own, variables
            kind = "an AND of ORs" if own == AND else "an OR of ANDs"
            how = "stricter: all of them" if own == AND else "looser: any one of them"
            inexact[names[v]] = (f"{names[v]}: marginal condition {forms[names[v]]} is {kind}, which one AND/OR "
                                 f"node cannot express; kept as {own.upper()} over {', '.join(names[x] for x in ps)} "
                                 f"({how}); its edges are exact")
        if v in capped and names[v] not in inexact:
            inexact[names[v]] = (f"{names[v]}: marginal condition has more than {MAX_TERMS} terms; approximated "
                                 f"by AND over its {len(ps)} variables")
            t = AND
        types.append(t)
        parents.append(tuple(new_index[x] for x in ps))
    marg = SubgoalGraph(tuple(names[v] for v in visible), tuple(types), tuple(parents), new_index[graph.goal])
    via, makes = _via(graph, hid, marg, visible, cond)
    return Marginalised(marg, graph, tuple(names[i] for i in sorted(hid)), visible, inexact, via, forms, makes)


def _via(graph: SubgoalGraph, hid: set[int], marg: SubgoalGraph, visible: tuple[int, ...], cond: dict):
    """For each marginalised edge, the hidden subgoals between its ends (hidden-only paths); and for
    each visible node, every hidden subgoal on a hidden-only path above it."""
    full_edges = set(graph.edge_names(include_action=True))
    out: dict[tuple[str, str], tuple[str, ...]] = {}
    makes: dict[str, tuple[str, ...]] = {}
    for k, v in enumerate(visible):
        # hidden ancestors of v reached through hidden nodes only
        up, stack = set(), [p for p in graph.parents[v] if p in hid]
        while stack:
            h = stack.pop()
            if h not in up:
                up.add(h)
                stack.extend(p for p in graph.parents[h] if p in hid)
        if not up:
            continue
        makes[marg.names[k]] = tuple(sorted(graph.names[h] for h in up))
        srcs = [marg.names[p] for p in marg.parents[k]] or [ACTION]
        for s in srcs:
            e = (s, marg.names[k])
            if e in full_edges:
                continue
            # the hidden nodes whose own marginal condition mentions s (A: the always-true ones)
            through = sorted(graph.names[h] for h in up
                             if (s == ACTION and frozenset() in cond[h]) or
                             (s != ACTION and any(graph.index(s) in t for t in cond[h])))
            out[e] = tuple(through or sorted(graph.names[h] for h in up))
    return out, makes


# ------------------------------------------------------------------ the world option
HIDDEN_STREAM = 0x48494444
"""Mixed into the hidden-set seed so the draw is its own stream (never a world's or a policy's)."""


def choose_hidden(graph: SubgoalGraph, request, seed: int | None = 0) -> tuple[int, ...]:
    """Full-graph indices of the subgoals to hide, from the world option ``hidden=``.

    ``request``: a fraction in [0, 1] of the non-goal subgoals (k = ⌊f·m + ½⌋ of the m = n − 1
    non-goal subgoals: round half up), drawn by a seeded permutation so that for one seed the
    10 % set is contained in the 20 % set; or names, as ``"a+b"`` or a list. ``None`` hides
    nothing. The draw depends only on the graph, the fraction and ``seed`` (never on the rule).
    """
    if request is None or (isinstance(request, str) and request.strip().lower() in ("", "none")):
        return ()
    if isinstance(request, (int, float, np.integer, np.floating)) and not isinstance(request, bool):
        f = float(request)
        if not 0.0 <= f <= 1.0:
            raise ValueError(f"hidden={request!r}: a fraction must lie in [0, 1] (or give names: hidden=a+b)")
        pool = np.array([i for i in range(graph.n) if i != graph.goal], dtype=np.int64)
        k = int(np.floor(f * len(pool) + 0.5))
        rng = np.random.default_rng(np.random.SeedSequence([HIDDEN_STREAM, int(seed or 0)]))
        return tuple(sorted(int(i) for i in rng.permutation(pool)[:k]))
    items = request.split("+") if isinstance(request, str) else list(request)
    out = []
    for raw in items:
        name = str(raw).strip()
        if not name:
            raise ValueError(f"hidden={request!r}: empty name (names are joined by '+', e.g. hidden=stick+coal)")
        if name not in graph.names:
            shown = ", ".join(graph.names[:20]) + (", ..." if graph.n > 20 else "")
            raise ValueError(f"hidden={request!r}: unknown subgoal {name!r}; subgoals: {shown}")
        i = graph.index(name)
        if i == graph.goal:
            raise ValueError(f"hidden={request!r}: the final goal {name!r} cannot be hidden")
        out.append(i)
    return tuple(sorted(set(out)))


def hidden_comparison(estimate_edges: Iterable[tuple[str, str]], marg: Marginalised, twins=()) -> dict:
    """SHD/missing/extra of an estimate (name edges, ``A`` edges allowed) against the full truth,
    the marginalised truth and the discoverable parents of the marginalised truth (subgoal edges;
    ``twins``: indistinguishable groups over the visible subgoals, whose out-edges are not discoverable)."""
    from hrc.graphs.discoverable import discoverable_parents
    from hrc.graphs.metrics import compare_graphs

    est = {tuple(e) for e in estimate_edges}
    refs = (("true", marg.full), ("marginalised", marg.graph), ("discoverable", discoverable_parents(marg.graph, twins)))
    out = {}
    for label, ref in refs:
        sub = compare_graphs(est, set(ref.edge_names(include_action=False)), include_action=False).to_dict()
        act = compare_graphs(est, set(ref.edge_names(include_action=True)), include_action=True)
        sub["with_action"] = {"shd": act.shd, "missing": act.missing, "extra": act.extra}
        out[label] = sub
    return out


def parse_hidden_arg(text: str | None):
    """A ``--hidden`` command-line value: a number is a fraction, anything else names (``a+b``)."""
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        return text.strip()
