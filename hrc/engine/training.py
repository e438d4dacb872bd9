"""The train and evaluate phases of :class:`~hrc.engine.engine.HRCEngine` (docs/method.md §3 "Training",
§9 "The loop"): a chunk of goal attempts shared round-robin by the round's candidates, acceptance into
CS, the evaluation of the final goal, and where the loop goes next (:mod:`hrc.engine.pacing`).

:class:`TrainPhase` is a part of HRCEngine: its methods read and update the engine's state, runner and
learner, and the engine's ``step()`` calls :meth:`TrainPhase._train` and :meth:`TrainPhase._evaluate`.
"""

from __future__ import annotations

import numpy as np

from hrc.engine import pacing, recovery
from hrc.engine.candidate_stats import CandidateStats
from hrc.engine.events import Evaluated, Event, SubgoalsTrained


class TrainPhase:
    """Training chunks, acceptance and evaluation (a part of :class:`~hrc.engine.engine.HRCEngine`)."""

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
                s, cfg, lambda held: recovery.undecided_children(self.data_x, self.data_xn, held, s, cfg)),
            queue_blind_sampling=lambda: recovery.queue_blind_sampling(s, cfg, self._goal_in_data()))
        if nxt.phase == "finish":
            s.finish_reason = nxt.reason
        return nxt.phase
