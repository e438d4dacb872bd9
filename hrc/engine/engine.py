"""HRCEngine: Algorithm 1 of docs/method.md §3 as a seeded, steppable state machine.

    IS, CS = [], []                                     # intervention / controllable sets
    iteration 0: sample with IS = {} (random actions) -> discover the roots -> train them
    repeat:
        choose     x = RANK(CS, model, goal); IS += x; CS -= x        -> InterventionChosen
        sample     D += intervention_sampling(policies, IS)           -> InterventionSampled
        discover   G = discovery(D, IS); R = reachable; update H      -> GraphUpdated
        train      train policies for R (chunks); accepted join CS    -> SubgoalsTrained
        evaluate   success of the final goal                          -> Evaluated
    until goal ∈ CS (trained to target) | CS empty | budget spent     -> Finished

``step()`` runs one phase and returns its event; ``run(until=...)`` loops. All randomness
comes from generators spawned from ``config.seed``; ``save``/``load`` checkpoint every
piece of state (JSON + torch state dicts + numpy arrays) so a resumed run continues
exactly as the uninterrupted one.

Decisions (where docs/method.md §3 leaves the loop open):

* Decision: training runs in chunks of ``train_chunk_attempts`` goal attempts (one
  SubgoalsTrained event each), each followed by an evaluation of the final goal (one
  Evaluated event), so the learning curve has a point every chunk. Before the goal has a
  policy (it is not in the hierarchy) its success is 0 by definition and no probes are
  spent evaluating it.
* Decision: the budget counts the training side (sampling + exploration + training);
  evaluation probes are counted and reported apart and do not stop the run. A sampling
  phase always completes (it may pass the budget); training stops at the budget exactly.
* Decision: reachable R uses the discovery result's *found* nodes (seen turning on from
  IS ∪ {A}); a node never seen turning on reads as parentless in a SubgoalGraph but is
  not a root.
* Decision: a candidate's hierarchy parents follow the latest estimate until it becomes
  controllable, then they are frozen (its policies were trained with those options).
* Decision: a candidate is accepted into CS the moment its success ratio over its last
  ``success_window`` attempts reaches ``controllable_threshold`` (after ``min_attempts``)
  and is trained no further as a candidate; the round ends when every candidate is
  accepted or has spent its own ``attempts_per_iteration``, and only
  then does the rule choose. A candidate that keeps failing triggers a recovery phase
  (``RecoveryConfig.rounds``, a RecoveryStarted event) before the next choice. At the round's end a candidate at or
  below ``keep_threshold`` that is not rising is set aside until its estimated parents
  change. When CS is empty the reachable candidates (set-aside ones included) get up to
  ``recovery.max_stall_rounds`` more rounds before the run ends with "controllable set empty".
* Decision: the hybrid rule's plan (the members of the chosen subset) is followed one
  member per iteration while its members stay in CS, without re-ranking.
* Decision: g costs passed to the rules are in docs/method.md §5's units: a subgoal made
  controllable when |IS| = k adds k + 1 to the accumulated cost; g(x) is that cost when x
  joined CS.
* Decision: intervention sampling is the project's one sampler
  (``hrc.sampling.sampler.sample_plans``, also behind ``hrc discover``) driven by the
  trained policies through ``HierarchicalRunner.sample``: every IS member is achieved in
  turn (any number of them), then Δ random steps.
* Decision (hidden EVs): the policies step the world through ``EpisodeMemory`` (RecoveryConfig.episode_memory);
  when nothing is reachable the loop's recovery sampling runs first, exploring to the episode's end
  (RecoveryConfig.empty_*), before the run ends "controllable set empty".
* Decision: oracle-* rules in a crafting world rank on ``TrueModel(true graph,
  ranking.oracle_activation_prob)``; in the synthetic world the activation probability is 1 and
  the noise is the world's ρ.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from hrc.engine import pacing, recovery
from hrc.engine.candidate_stats import CandidateStats
from hrc.engine.config import ORACLE_DISCOVERY, HRCConfig
from hrc.engine.events import (Evaluated, Event, Finished, GraphUpdated, InterventionChosen, InterventionSampled,
                               RecoveryStarted, SubgoalsTrained)
from hrc.engine.oracle_discovery import OracleDiscovery
from hrc.engine.state import EngineState
from hrc.envs.hidden_world import world_twin_groups
from hrc.graphs import discoverable_parents
from hrc.limits import check_replay_memory
from hrc.policies.hdqn import HierarchicalDQN
from hrc.policies.memory import EpisodeMemory
from hrc.policies.runner import HierarchicalRunner
from hrc.sampling.plans import intervention_plans

UNTIL = ("intervention", "iteration", "end")


class HRCEngine:
    """One HRC run. See the module docstring for the loop."""

    def __init__(self, config: HRCConfig):
        from hrc.envs import make_batched

        config.validate()
        self.config = cfg = config
        torch.set_num_threads(cfg.torch_threads)
        seq = np.random.SeedSequence(cfg.seed)
        s_engine, s_world, s_policy, s_torch = seq.spawn(4)
        self.rng = np.random.default_rng(s_engine)          # attempt scheduling, ranking ties
        self.world_rng = np.random.default_rng(s_world)     # layouts, start cells, world noise
        self.policy_rng = np.random.default_rng(s_policy)   # exploration, replay sampling
        options = dict(cfg.env_options)
        if cfg.goal is not None:
            options["goal"] = cfg.goal
        self.world = make_batched(cfg.env, cfg.num_envs, cfg.seed, rng=self.world_rng, **options)  # seed: hidden= draw
        self.true_graph = self.world.subgoal_graph
        self.twins = world_twin_groups(self.world)   # twins (one action makes them together): crafting worlds only
        self.discoverable_graph = discoverable_parents(self.true_graph, self.twins)
        self.names = tuple(self.true_graph.names)
        self.n = len(self.names)
        self.goal = int(self.true_graph.goal)
        self._check_goal_reachable()
        # the world as the agent's policies step it: with its episode memory (RecoveryConfig.episode_memory)
        # nothing here reads what the agent cannot know (the hidden list, the true graph, the rule's model)
        agent_world = EpisodeMemory(self.world) if cfg.recovery.episode_memory != "off" else self.world
        self.memory = agent_world if isinstance(agent_world, EpisodeMemory) else None
        # the replay buffers' size from the world's shape, refused before any of them is allocated
        check_replay_memory(self.n, agent_world.obs_dim, cfg.policy.replay_capacity, cfg.policy.replay_capacity_high)
        self.learner = HierarchicalDQN(agent_world.obs_dim, self.n, self.world.n_actions, cfg.policy,
                                       seed=int(s_torch.generate_state(1)[0]))
        self.runner = HierarchicalRunner(agent_world, self.learner, cfg.policy, self.policy_rng)
        self.method = None
        if cfg.discovery != ORACLE_DISCOVERY:
            from hrc.discovery import get_method
            self.method = get_method(cfg.discovery, **({"seed": cfg.seed} if cfg.discovery == "sdi" else {}))
        # ---- state (everything below is checkpointed): the loop's in EngineState, D as arrays
        self.state = EngineState()
        self.data_x = np.zeros((0, self.n), dtype=np.uint8)
        self.data_xn = np.zeros((0, self.n), dtype=np.uint8)
        self.data_a = np.zeros(0, dtype=np.int64)
        self.result = None               # last discovery result (refit from D after a load)
        self._data_model = None          # (rows of D, AllDataModel): the ranking model, refitted per size of D
        self.events: list[Event] = []
        self._wall_offset = 0.0
        self._t0 = time.perf_counter()

    def _check_goal_reachable(self) -> None:
        """Refuse, before any training, a goal that no sequence of activations can turn on."""
        ok = self._achievable()
        if not ok[self.goal]:
            missing = [self.names[i] for i in sorted(self.true_graph.ancestors(self.goal) | {self.goal}) if not ok[i]]
            raise ValueError(f"goal {self.names[self.goal]!r} is unreachable in {self.config.env}: "
                             f"no sequence of actions can achieve {', '.join(missing)}")

    def _achievable(self) -> np.ndarray:
        """Subgoals some action sequence can achieve; in a crafting world only objects on the map count."""
        book, counts = self.world.book, self.world.counts
        if book is None or counts is None:
            return self.true_graph.achievable()
        ok = np.zeros(len(book.items), dtype=bool)
        changed = True
        while changed:  # fixed point: an item is obtainable by some recipe whose station/resource is placed
            changed = False
            for r in book.recipes:
                i = book.item_index(r.item)
                if not ok[i] and counts.get(r.at, 0) > 0 and all(ok[book.item_index(q)] for q in r.requires):
                    ok[i] = changed = True
        return ok[self.world.visible]  # the agent's subgoals (a HiddenEVWorld sees only some)

    # ================================================================== the loop
    def step(self, choice: int | str | None = None) -> Event:
        """Advance one phase of Algorithm 1; returns its event.

        ``choice`` (only in the choose phase): a subgoal name or subgoal index of a member of
        CS; the engine intervenes on it instead of the rule's pick (see :meth:`_choose`).
        """
        self._apply_step_limits()
        if self.memory is not None:     # RecoveryConfig.episode_memory (a load restores memory_shown)
            self.memory.enabled = self.config.recovery.episode_memory == "on" or self.state.memory_shown
        if self.state.phase == "done":
            raise RuntimeError(f"the run has finished ({self.state.finish_reason}); nothing left to step")
        if choice is not None:
            if self.state.phase != "choose":
                raise ValueError(f"a choice can only be given when the engine is choosing an intervention; "
                                 f"it is in the {self.state.phase!r} phase")
            event = self._choose(self._resolve_choice(choice))
        else:
            handler = {"choose": self._choose, "sample": self._sample, "discover": self._discover,
                       "train": self._train, "evaluate": self._evaluate, "finish": self._finish,
                       "recover": self._recover}[self.state.phase]
            event = handler()
        self.events.append(event)
        return event

    def _apply_step_limits(self) -> None:
        """The runner's primitive step limits from the state (RecoveryConfig.step_limit_growths; a load restores them)."""
        limit = self.runner.primitive_step_limit
        limit[:] = self.config.policy.step_limit
        for i, h in self.state.step_limits.items():
            limit[i] = h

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

    def run(self, until: str | int = "end", max_probes: int | None = None,
            callback: Callable[[Event], None] | None = None) -> list[Event]:
        """Step until the next intervention is chosen, the iteration ends, the run ends, or
        ``max_probes`` total system probes (an int ``until`` means the same)."""
        if isinstance(until, int) and not isinstance(until, bool):
            max_probes, until = until, "end"
        if until not in UNTIL:
            raise ValueError(f"until must be one of {', '.join(UNTIL)} or a probe count, got {until!r}")
        out: list[Event] = []
        while not self.finished:
            if max_probes is not None and self.total_probes >= max_probes:
                break
            ev = self.step()
            out.append(ev)
            if callback is not None:
                callback(ev)
            if until == "intervention" and isinstance(ev, InterventionChosen):
                break
            if until == "iteration" and self.state.phase in ("choose", "finish"):
                break
        return out

    # ------------------------------------------------------------------ choose (RANK)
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

    # ------------------------------------------------------------------ sample
    def _sample(self) -> Event:
        cfg = self.config
        targets = sorted(self.state.intervened, key=lambda i: (self.level(i), i))
        describe = self.world.describe_layout
        n_new_only = int(round(cfg.new_only_fraction * cfg.samples_per_iteration)) if len(targets) > 1 else 0
        plans = intervention_plans(targets, self.state.intervened[-1] if targets else -1,
                                   cfg.samples_per_iteration, n_new_only)
        out = self.runner.sample(targets, len(plans), cfg.delta, learn=True, n_replay=cfg.n_replay,
                                 describe=describe, plans=plans)
        parts = [out]
        for part in parts:
            self.data_x = np.concatenate([self.data_x, part.x_t])
            self.data_xn = np.concatenate([self.data_xn, part.x_next])
            self.data_a = np.concatenate([self.data_a, part.action])
            self.state.probes["sampling"] += part.reach_probes
            self.state.probes["exploration"] += part.explore_probes
        reach, explore = sum(p.reach_probes for p in parts), sum(p.explore_probes for p in parts)
        self.state.phase = "discover"
        replay = [{"layout": r["layout"],
                   "steps": [dict(s, items=[self.names[i] for i in s["items"]]) for s in r["steps"]]}
                  for r in out.replay]
        return InterventionSampled(**self._common(), intervention_set=[self.names[i] for i in self.state.intervened],
                                   trajectories=sum(p.trajectories for p in parts),
                                   transitions=int(sum(len(p.action) for p in parts)),
                                   total_transitions=int(len(self.data_a)), probes_spent=reach + explore,
                                   reach_probes=reach, explore_probes=explore,
                                   reached_all=sum(p.reached_all for p in parts), replay=replay,
                                   goal_in_data=self.goal_seen())

    # ------------------------------------------------------------------ discover
    def _fit(self):
        if self.method is None:
            return OracleDiscovery(self.true_graph, self.state.intervened, self._true_model())
        from hrc.discovery import TransitionData

        if len(self.data_a) == 0:
            return None
        from hrc.discovery.groups import indistinguishable_groups, with_held_twins

        # recovery data held CS members too
        sources = frozenset(self.state.intervened) | frozenset(self.state.recovery_held)
        groups = indistinguishable_groups(self.data_x, self.data_xn)
        data = TransitionData(self.data_x, self.data_xn, self.data_a, with_held_twins(sources, groups), self.names)
        return self.method.fit(data, goal=self.goal, groups=groups)

    def _discover(self) -> Event:
        self.result = res = self._fit()
        names = self.names
        edges = sorted(res.edges()) if res is not None else []
        old, new = set(self.state.edges), set(edges)
        self.state.edges = edges
        reachable = sorted(res.reachable(self.state.intervened, self.state.controllable)) if res is not None else []
        # update H: a reachable subgoal's hierarchy parents are its estimated parents (all in IS)
        on_demand = self.config.reachable_training == "on-demand"
        self.state.reachable = []
        self.state.deferred = []
        for i in reachable:
            parents = res.held_parents(i, self.state.intervened)   # a twin outside IS stands for its member in IS
            if self.state.hierarchy.get(i) != parents:
                self.state.failed_rounds.pop(i, None)  # a new estimate: its failures so far do not count against it
            if self.state.set_aside.get(i) == parents:
                continue  # failed with exactly these parents before; wait for the estimate to change
            self.state.set_aside.pop(i, None)
            self.state.hierarchy[i] = parents
            if on_demand and i != self.goal and i not in self.state.demanded:
                self.state.deferred.append(i)   # trained only once the rule chooses it
            else:
                self.state.reachable.append(i)
        self._install_hierarchy(res)
        cmp = res.compare(self.true_graph, self.twins, self.world.full_graph) if res is not None else None
        pick = (lambda d: {"shd": int(d["shd"]), "missing": int(d["missing"]), "extra": int(d["extra"])})
        self.state.phase = "train"
        return GraphUpdated(**self._common(), method=self.config.discovery, edges=[list(e) for e in edges],
                            added=[list(e) for e in sorted(new - old)], removed=[list(e) for e in sorted(old - new)],
                            edge_scores={f"{s}->{t}": float(v) for (s, t), v in sorted(res.edge_scores.items())}
                            if res is not None else {},
                            shd_true=pick(cmp["true"]) if cmp else {}, shd_discoverable=pick(cmp["discoverable"])
                            if cmp else {}, shd_marginalised=pick(cmp["marginalised"]) if cmp else {},
                            hidden=list(self.world.hidden_names),
                            hidden_notes=self.world.notes_for([names[i] for i in reachable]),
                            reachable=[names[i] for i in reachable],
                            levels={names[i]: self.level(i) for i in sorted(self.state.hierarchy)},
                            groups=[[names[i] for i in g] for g in getattr(res, "groups", ())],
                            fit_seconds=float(getattr(res, "fit_seconds", 0.0)) if res is not None else 0.0)

    def level(self, i: int) -> int:
        """Hierarchy level (docs/method.md §2) of subgoal i; -1 outside H (see EngineState.level)."""
        return self.state.level(i)

    def _install_hierarchy(self, res) -> None:
        parents = [self.state.hierarchy.get(i, ()) for i in range(self.n)]
        levels = np.array([self.level(i) for i in range(self.n)], dtype=np.int64)
        types = res.graph.types if res is not None else self.true_graph.types
        self.learner.set_hierarchy(parents, levels, np.array([t == "and" for t in types]))

    # ------------------------------------------------------------------ train
    def _training_goals(self) -> list[int]:
        goals = [i for i in self.state.reachable if i not in self.state.controllable]
        if self.goal in self.state.controllable and self.state.goal_extra_used < self.config.goal_extra_attempts:
            goals.append(self.goal)  # keep improving the goal policy toward goal_target_success
        return goals

    def _train(self) -> Event:
        cfg = self.config
        goals = self._training_goals()
        chunk = cfg.train_chunk_attempts   # the round's budget is per candidate (attempts_per_iteration): in pick()
        if self.goal in self.state.controllable:  # improving the goal policy is not bound to an iteration's budget
            chunk = min(cfg.train_chunk_attempts, cfg.goal_extra_attempts - self.state.goal_extra_used)
        active = list(goals)
        assigned = 0          # attempts handed out in this chunk
        turn = 0              # round-robin position over ``active``
        for i in goals:
            st = self.state.stats.setdefault(i, CandidateStats())
            if st.round_attempts == 0:
                st.round_start_ratio = st.ratio
        before = {i: self.state.stats[i].probes for i in goals}

        # attempts each candidate may still start in this round
        left = {i: cfg.attempts_per_iteration - self.state.stats[i].round_attempts for i in goals}

        def pick(k: int) -> np.ndarray:
            nonlocal assigned, turn
            out = []
            while len(out) < k and assigned < chunk and active:
                i = active[turn % len(active)]
                if i not in self.state.controllable and left[i] <= 0:
                    active.remove(i)  # its round budget is spent; the others go on
                    continue
                left[i] -= 1
                out.append(i)
                turn += 1
                assigned += 1
            return np.array(out, dtype=np.int64)

        def report(g: np.ndarray, ok: np.ndarray, steps: np.ndarray) -> None:
            for gi, oi, si in zip(g.tolist(), ok.tolist(), steps.tolist()):
                st = self.state.stats[gi]
                st.probes += int(si)
                st.round_probes += int(si)
                if gi in self.state.controllable and gi != self.goal:
                    continue  # accepted while this attempt was in flight: its ratio is settled
                st.record(bool(oi), cfg.success_window)
                if gi == self.goal and gi in self.state.controllable:
                    self.state.goal_extra_used += 1
                if gi not in self.state.controllable and st.ratio >= cfg.controllable_threshold \
                        and len(st.window) >= cfg.min_attempts:
                    self._accept(gi)
                    if gi in active and gi != self.goal:
                        active.remove(gi)

        spent = 0
        if goals and chunk > 0:
            explore = np.zeros(self.n, dtype=bool)
            explore[goals] = True
            cap = cfg.budget - self.training_probes
            spent = self.runner.run_attempts(pick, report, learn=True, explore_goals=explore, probe_cap=cap)
        self.state.probes["training"] += spent
        self.state.round_attempts += max(assigned, chunk if not goals else 0)
        self.state.phase = "evaluate"
        results = [{"subgoal": self.names[i], "attempts": self.state.stats[i].round_attempts,
                    "success": self._ratio(i), "probes": self.state.stats[i].round_probes,
                    "chunk_probes": self.state.stats[i].probes - before[i],
                    "accepted": i in self.state.controllable or i in self.state.intervened,
                    **({"horizon": self.state.step_limits[i]} if i in self.state.step_limits else {})} for i in goals]
        return SubgoalsTrained(**self._common(), results=results,
                               controllable=[self.names[i] for i in self.state.controllable],
                               round_attempts=self.state.round_attempts)

    def _ratio(self, i: int) -> float:
        return pacing.ratio(self.state, i)

    def _accept(self, i: int) -> None:
        """Candidate i joins CS; g(i) = the docs/method.md §5 cost accumulated so far (|IS| + 1 per subgoal)."""
        self.state.controllable.append(i)
        self.state.cum_cost += len(self.state.intervened) + 1
        self.state.g_costs[i] = self.state.cum_cost
        self.state.trained_order.append(self.names[i])
        self.state.stall_rounds = 0

    # ------------------------------------------------------------------ evaluate
    def _evaluate(self) -> Event:
        cfg = self.config
        if self.learner.level_of[self.goal] >= 0:
            results: list[bool] = []
            left = {"n": cfg.eval_episodes}

            def pick(k: int) -> np.ndarray:
                m = min(k, left["n"])
                left["n"] -= m
                return np.full(m, self.goal, dtype=np.int64)

            def report(g, ok, steps) -> None:
                results.extend(bool(v) for v in ok)

            none = np.zeros(self.n, dtype=bool)
            spent = self.runner.run_attempts(pick, report, learn=False, explore_goals=none, evaluation=True)
            self.state.probes["evaluation"] += spent
            self.state.success, episodes, note = float(np.mean(results)), len(results), ""
        else:
            spent, episodes, self.state.success = 0, 0, 0.0
            note = "the goal has no policy yet (not reachable in the estimated graph): success 0 by definition"
        self.state.phase = self._after_evaluation()
        return Evaluated(**self._common(), goal=self.names[self.goal], episodes=episodes, success=self.state.success,
                         eval_probes=spent, training_probes=self.training_probes, note=note)

    def _after_evaluation(self) -> str:
        """Where the loop goes after a training chunk and its evaluation (hrc.engine.pacing)."""
        s, cfg = self.state, self.config
        nxt = pacing.after_evaluation(
            s, cfg, self.goal, self.training_probes,
            queue_recovery=lambda pending, blocked: recovery.queue_recovery(s, cfg, pending, blocked),
            queue_empty_recovery=lambda: recovery.queue_empty_recovery(
                s, cfg, lambda held: recovery.undecided_children(self.data_x, self.data_xn, held, s, cfg)))
        if nxt.phase == "finish":
            s.finish_reason = nxt.reason
        return nxt.phase

    # ------------------------------------------------------------------ recover
    def _recover(self) -> Event:
        """Recovery sampling (hrc.engine.recovery), then discovery is refitted and the subgoals re-queued."""
        names = self.names
        held = self.state.held_set()
        plans, delta = recovery.recovery_plans(self.state, self.config, held, self.rng, self.world.max_steps)
        out = self.runner.sample(held, len(plans), delta, learn=True, plans=plans)
        self.data_x = np.concatenate([self.data_x, out.x_t])
        self.data_xn = np.concatenate([self.data_xn, out.x_next])
        self.data_a = np.concatenate([self.data_a, out.action])
        self.state.probes["sampling"] += out.reach_probes
        self.state.probes["exploration"] += out.explore_probes
        self.state.recovery_held = sorted(set(self.state.recovery_held) | set(self.state.controllable))
        queue, self.state.recovery_queue = self.state.recovery_queue, []
        for i in queue:
            self.state.recovered_with[i] = list(held)
        self.state.phase = "discover"
        return RecoveryStarted(**self._common(), purpose="recovery", subgoals=[names[i] for i in queue],
                               failed_rounds={names[i]: int(self.state.failed_rounds.get(i, 0)) for i in queue},
                               parents={names[i]: [names[p] for p in self.state.hierarchy.get(i, ())] for i in queue},
                               held=[names[i] for i in held], trajectories=out.trajectories,
                               transitions=int(len(out.action)), probes_spent=out.reach_probes + out.explore_probes,
                               reach_probes=out.reach_probes, explore_probes=out.explore_probes,
                               goal_in_data=self.goal_seen())

    def _finish(self) -> Event:
        self.state.phase = "done"
        return Finished(**self._common(), reason=self.state.finish_reason or "budget")

    # ================================================================== state
    @property
    def finished(self) -> bool:
        return self.state.phase == "done"

    @property
    def training_probes(self) -> int:
        """Probes that count toward the budget and the learning curve's x-axis (evaluation excluded)."""
        return self.state.training_probes

    @property
    def total_probes(self) -> int:
        return self.state.total_probes

    @property
    def reference_probes(self) -> int:
        """Published-code style count: exploration + training (reaching the interventions left out)."""
        return self.state.probes["exploration"] + self.state.probes["training"]

    @property
    def wall(self) -> float:
        return self._wall_offset + time.perf_counter() - self._t0

    def _common(self) -> dict:
        return {"iteration": self.state.iteration, "probes": self.total_probes,
                "probes_by_phase": dict(self.state.probes),
                "reference_probes": self.reference_probes, "wall": round(self.wall, 3)}

    def describe(self) -> dict:
        """Inspectable, JSON-able view of the run (names, not indices)."""
        nm = self.names
        return {
            "phase": self.state.phase, "iteration": self.state.iteration, "finished": self.finished,
            "finish_reason": self.state.finish_reason, "goal": nm[self.goal],
            "intervention_set": [nm[i] for i in self.state.intervened],
            "controllable_set": [nm[i] for i in self.state.controllable],
            "reachable": [nm[i] for i in self.state.reachable],
            "deferred": [nm[i] for i in self.state.deferred],
            "hierarchy": {nm[i]: {"parents": [nm[p] for p in ps], "level": self.level(i)}
                          for i, ps in sorted(self.state.hierarchy.items())},
            "levels": {nm[i]: self.level(i) for i in sorted(self.state.hierarchy)},
            "estimated_edges": [list(e) for e in self.state.edges],
            "probes_by_phase": dict(self.state.probes), "probes": self.total_probes,
            "training_probes": self.training_probes, "reference_probes": self.reference_probes,
            "success": self.state.success, "subgoals_trained": list(self.state.trained_order),
            "success_ratios": {nm[i]: self._ratio(i) for i in sorted(self.state.stats)},
        }

    def render(self):
        """RGB image of world 0, or None when the world cannot draw."""
        try:
            return self.world.render(0)
        except Exception:  # rendering is optional decoration; never break a run over it
            return None

    # ================================================================== checkpoints
    def save(self, directory: str | Path) -> Path:
        """Write the checkpoint: state.json, torch.pt (state dicts), arrays.npz, events.jsonl."""
        from hrc.engine.checkpoint import save_engine
        return save_engine(self, Path(directory))

    @classmethod
    def load(cls, directory: str | Path) -> "HRCEngine":
        from hrc.engine.checkpoint import load_engine
        return load_engine(cls, Path(directory))
