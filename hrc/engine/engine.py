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

from hrc.engine import recovery
from hrc.engine.choosing import ChoosePhase
from hrc.engine.config import ORACLE_DISCOVERY, HRCConfig
from hrc.engine.events import Event, Finished, GraphUpdated, InterventionChosen, InterventionSampled, RecoveryStarted
from hrc.engine.oracle_discovery import OracleDiscovery
from hrc.engine.state import EngineState
from hrc.engine.training import TrainPhase
from hrc.envs.hidden_world import world_twin_groups
from hrc.graphs import discoverable_parents
from hrc.limits import check_replay_memory
from hrc.policies.hdqn import HierarchicalDQN
from hrc.policies.memory import EpisodeMemory
from hrc.policies.runner import HierarchicalRunner
from hrc.sampling.plans import intervention_plans

UNTIL = ("intervention", "iteration", "end")


class HRCEngine(ChoosePhase, TrainPhase):
    """One HRC run. See the module docstring for the loop; the choose phase is
    :class:`~hrc.engine.choosing.ChoosePhase`, training and evaluation :class:`~hrc.engine.training.TrainPhase`."""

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
        purpose = "pregoal" if self.state.blind_sampling_due else "recovery"
        self.state.blind_sampling_due = False
        self.state.phase = "discover"
        return RecoveryStarted(**self._common(), purpose=purpose, subgoals=[names[i] for i in queue],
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
