"""The choose phase of :class:`~hrc.engine.engine.HRCEngine` (line "RANK" of Algorithm 1, docs/method.md §3
and §4): what the rule picks, the model it ranks on, the g costs it reads, a user's choice instead of
the rule's, and the preview the app's "be the rule" shows.

:class:`ChoosePhase` is a part of HRCEngine: its methods read and update the engine's state, generator,
world and discovery result, and the engine's ``step()`` calls :meth:`ChoosePhase._choose`.
"""

from __future__ import annotations

import numpy as np

from hrc.engine.events import Event, InterventionChosen
from hrc.engine.oracle_discovery import OracleDiscovery


class ChoosePhase:
    """RANK, then IS += x, CS -= x (a part of :class:`~hrc.engine.engine.HRCEngine`)."""

    def _choice_set(self) -> list[int]:
        """What the rule chooses among: CS, and with reachable_training "on-demand" the deferred reachable set."""
        return list(self.state.controllable) + list(self.state.deferred)

    def _resolve_choice(self, choice: int | str) -> int:
        valid = ", ".join(self.names[i] for i in self._choice_set())
        if isinstance(choice, str) and choice in self.names:
            x = self.names.index(choice)
        elif isinstance(choice, (int, np.integer)) and not isinstance(choice, bool) and 0 <= int(choice) < self.n:
            x = int(choice)
        else:
            raise ValueError(f"choice {choice!r} is not a subgoal name or index; valid candidates: {valid}")
        if x not in self._choice_set():
            raise ValueError(f"choice {self.names[x]!r} is not in the controllable set; valid candidates: {valid}")
        return x

    def _choose(self, choice: int | None = None) -> Event:
        """RANK, then IS += x, CS -= x.

        Decision (user override): with ``choice`` the rule is still evaluated exactly as without
        it (same RNG consumption), so a run is a deterministic function of (seed, choices); the
        event records ``chosen_by`` = "user" and the rule's own pick in ``rule_pick``. A choice
        that differs from the rule's pick clears the hybrid plan (the plan was built for the
        rule's subset); a choice equal to it keeps the plan.
        """
        names = self.names
        pick = self._rule_pick(self.rng)
        x_rule, res = pick["x"], pick["result"]
        if res is None:                  # following the hybrid plan
            self.state.plan.pop(0)
        else:
            choosable = self._choice_set()
            self.state.plan = [int(p) for p in res.plan if int(p) != x_rule and int(p) in choosable]
        x = x_rule if choice is None else choice
        if x != x_rule:
            self.state.plan = []
        train_first = x in self.state.deferred
        if train_first:                  # HRCConfig.reachable_training "on-demand": train x, then intervene on it
            self.state.deferred.remove(x)
            self.state.demanded = [x]
            if x not in self.state.reachable:
                self.state.reachable.append(x)
            self.state.phase = "train"
        else:
            self.state.intervened.append(x)
            self.state.controllable.remove(x)
            self.state.phase = "sample"
        return InterventionChosen(**self._common(), rule=pick["rule"], candidates=pick["candidates"],
                                  tie_break=pick["tie_break"], chosen=names[x], plan=pick["plan"],
                                  chosen_by="rule" if choice is None else "user", rule_pick=names[x_rule],
                                  ece_defined=pick["ece_defined"], goal_in_data=self.goal_seen(),
                                  train_first=train_first)

    def _rule_pick(self, rng: np.random.Generator, rule: str | None = None, follow_plan: bool = True) -> dict:
        """What ``rule`` (default: the configured one) picks now, consuming ``rng`` like the step does.

        With ``follow_plan`` and a hybrid plan still in CS, the pick is the plan's next member and
        nothing is ranked (``result`` None, no candidates, no randomness used).
        """
        from hrc.ranking import rank

        cfg, names = self.config, self.names
        rule = cfg.rule if rule is None else rule
        choosable = self._choice_set()
        if follow_plan and self.state.plan and self.state.plan[0] in choosable:
            x = self.state.plan[0]
            return {"x": x, "result": None, "rule": rule, "candidates": [],
                    "plan": [names[p] for p in self.state.plan[1:]],
                    "tie_break": f"following the hybrid plan: {names[x]} is the next member of the chosen subset",
                    "ece_defined": self._goal_in_data()}
        opts = cfg.ranking
        res = rank(rule, choosable, self.state.intervened, self._ranking_model(), self.goal,
                   self._g_costs(choosable), rng, n_rollouts=opts.rollouts, horizon=cfg.delta,
                   max_enumerate=opts.max_enumerate, tie_break=opts.tie_break, goal_in_data=self._goal_in_data())
        return {"x": int(res.chosen), "result": res, "rule": res.rule,
                "candidates": [c.to_dict(names) for c in res.candidates], "plan": [names[p] for p in res.plan],
                "tie_break": res.tie_break, "ece_defined": res.ece_defined}

    def _g_costs(self, choosable: list[int]) -> dict[int, float]:
        """g of each candidate (docs/method.md, "Costs"): the cost accumulated when it joined CS; a deferred
        subgoal (reachable_training "on-demand") is scored with what joining CS now would make it."""
        s = self.state
        pending = s.cum_cost + len(s.intervened) + 1
        return {i: s.g_costs[i] if i in s.g_costs else pending for i in choosable}

    def preview_choice(self) -> dict:
        """The coming choice, without changing the engine: a JSON-able dict for "be the rule".

        Keys: ``iteration``, ``rule``, ``rule_pick`` (what ``step()`` would choose), ``following_plan``
        (the pick is the next member of a hybrid plan: the step then ranks nothing), ``plan``,
        ``tie_break`` (the rule's sentence), ``ece_defined`` (False: the goal has not appeared in the
        data yet), ``candidates`` (as the rule scores them now, each {subgoal, ece, ece_se, g, h, f,
        has_path, h_kind, subset, score}; infinite h/f/score are null, ``has_path`` False where h is
        infinite), ``valid_choices`` (names accepted by ``step(choice=...)``) and ``base_rules``
        ({random, ece, shortest-path, hybrid} → the name each would pick, on the same model).
        Every ranking here runs on a copy of the engine's generator: the run is left untouched.
        """
        if self.state.phase != "choose":
            raise ValueError("preview_choice needs the engine in the choose phase; "
                             f"it is in the {self.state.phase!r} phase")
        import copy

        from hrc.ranking import BASE_RULES

        names = self.names
        pick = self._rule_pick(copy.deepcopy(self.rng))
        following = pick["result"] is None
        scored = self._rule_pick(copy.deepcopy(self.rng), follow_plan=False) if following else pick
        base = {}
        for r in BASE_RULES:     # the configured rule's own ranking is reused: same generator state, same result
            res = scored if r == self.config.rule else self._rule_pick(copy.deepcopy(self.rng), r, follow_plan=False)
            base[r] = names[res["x"]]
        return {"iteration": self.state.iteration, "rule": self.config.rule, "rule_pick": names[pick["x"]],
                "following_plan": following, "plan": pick["plan"], "tie_break": pick["tie_break"],
                "ece_defined": pick["ece_defined"], "candidates": scored["candidates"],
                "valid_choices": [names[i] for i in self._choice_set()], "base_rules": base}

    def _goal_in_data(self) -> bool:
        """Is ECE toward the goal defined? It is once the goal has turned on in D (:meth:`goal_seen`);
        oracle rules rank on the true model, where it always is."""
        if self.config.rule.startswith("oracle-"):
            return True
        return self.goal_seen()

    def goal_seen(self) -> bool:
        """Has the goal ever turned on in D? Until it has, every choice is blind (docs/method.md, "The blind
        phase"), whatever the rule ranks on."""
        return bool(self.data_xn[:, self.goal].any() or self.data_x[:, self.goal].any())

    def _ranking_model(self):
        """The model the rules rank on: the true one (oracle-* rules, oracle discovery), else
        :class:`hrc.ranking.data_model.AllDataModel` fitted on every row of D, once per size of D (a
        derived cache, refitted identically after a load).
        """
        from hrc.ranking.data_model import AllDataModel

        if self.config.rule.startswith("oracle-"):
            return self._true_model()
        if isinstance(self.result, OracleDiscovery):
            return self.result.mechanisms
        cached = self._data_model
        if cached is None or cached[0] != len(self.data_a):
            model = AllDataModel.fit(self.data_x, self.data_xn, self.data_a, self.names, self.goal)
            self._data_model = cached = (len(self.data_a), model)
        return cached[1]

    def _true_model(self):
        from hrc.ranking import TrueModel

        if self.world.noise is not None:  # synthetic A-SCM: every due node activates each step w.p. 1 - ρ
            return TrueModel(self.true_graph, 1.0, noise=float(self.world.noise))
        return TrueModel(self.true_graph, self.config.ranking.oracle_activation_prob, noise=0.0)
