"""Runs the hierarchical policies on a batched world: every env at once, one forward pass
per level per step.

Each env carries a *call stack* of frames (numpy arrays indexed [env, depth]):

* a **higher frame** pursues subgoal g at level ≥ 1: it chooses an option (an unheld
  hierarchy parent of g, or SELF), pushes that option's frame, and when the option ends
  stores the option transition and chooses again (at most ``step_limit_high`` choices);
* a **primitive frame** pursues subgoal g with the level-0 policy conditioned on g for
  at most ``step_limit`` primitive steps (a level-0 subgoal, or SELF of a higher one).

A frame ends when its subgoal or that of any frame below it is achieved, when its
budget is spent, or when the episode is over. Everything per step is vectorised over
envs; Python loops run only over stack depth and hierarchy levels.

Jobs: an env either makes an *attempt* (reach one subgoal from a fresh episode; training
or evaluation) or collects one *intervention-sampling trajectory* (achieve the members
of the intervention set with their policies, then ``delta`` random actions whose
transitions on objects are recorded for causal discovery).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from hrc.policies.config import PolicyConfig
from hrc.policies.hdqn import HierarchicalDQN

IDLE, ATTEMPT, SAMPLE = 0, 1, 2


class PhaseInterrupted(Exception):
    """An intervention sampling was abandoned because ``HierarchicalRunner.interrupt()`` said stop."""


@dataclass
class SampleOutcome:
    """Intervention-sampling result: exploration transitions plus probe counts."""

    x_t: np.ndarray
    x_next: np.ndarray
    action: np.ndarray
    trajectories: int
    reach_probes: int
    explore_probes: int
    reached_all: int                 # trajectories whose every intervention target was held before exploring
    replay: list[dict] = field(default_factory=list)


class HierarchicalRunner:
    """Drives ``world`` (a :class:`~hrc.envs.protocol.BatchedWorld`; it reads ``num_envs``, ``n_subgoals``,
    ``n_actions``, ``obs_dim``, ``max_steps``, ``items``, ``reset`` and ``step``, and the sampler what
    :func:`hrc.sampling.sampler.sample_plans` names) with the policies of ``learner``."""

    def __init__(self, world, learner: HierarchicalDQN, cfg: PolicyConfig, rng: np.random.Generator):
        self.world, self.learner, self.cfg, self.rng = world, learner, cfg, rng
        B, n = world.num_envs, world.n_subgoals
        self.B, self.n, self.SELF = B, n, n
        self.D = n + 1  # deepest stack: one higher frame per level plus a primitive frame
        self.arange = np.arange(B)
        # the call stack of every env: frames 0 .. depth-1 are live, frame depth-1 is the top
        self.depth = np.zeros(B, dtype=np.int64)                      # live frames per env
        self.frame_goal = np.zeros((B, self.D), dtype=np.int64)       # the subgoal each frame pursues
        self.frame_is_higher = np.zeros((B, self.D), dtype=bool)      # True: chooses options; False: primitive steps
        self.frame_used = np.zeros((B, self.D), dtype=np.int64)       # primitive steps (or option choices) spent
        self.frame_option = np.zeros((B, self.D), dtype=np.int64)     # a higher frame's current option (SELF = n)
        self.frame_option_obs = np.zeros((B, self.D, world.obs_dim), dtype=np.float32)  # obs when that option began
        self.frame_testing = np.zeros((B, self.D), dtype=bool)        # HAC subgoal testing: act greedily
        self.primitive_step_limit = np.full(n, cfg.step_limit, dtype=np.int64)
        """Primitive steps a level-0 frame pursuing each subgoal gets (``PolicyConfig.step_limit``; the engine
        lengthens a stuck subgoal's, RecoveryConfig.step_limit_growths)."""
        self.job = np.zeros(B, dtype=np.int64)
        self._last_actions = np.zeros(B, dtype=np.int64)
        self.obs = world.reset()
        self.items = world.items
        # level-0 history for hindsight relabelling (last `step_limit` steps per env)
        H = cfg.step_limit
        self.h_obs = np.zeros((B, H, world.obs_dim), dtype=np.float32)
        self.h_next = np.zeros((B, H, world.obs_dim), dtype=np.float32)
        self.h_act = np.zeros((B, H), dtype=np.int64)
        self.h_items = np.zeros((B, H, n), dtype=bool)
        self.h_len = np.zeros(B, dtype=np.int64)
        self.h_pos = np.zeros(B, dtype=np.int64)
        self.interrupt: Callable[[], bool] | None = None
        """The app's Stop (checked every primitive step; not state): training attempts end as at the
        probe cap, a sampling tick raises PhaseInterrupted before it changes anything."""

    # ================================================================== public phases
    def run_attempts(self, pick: Callable[[int], np.ndarray], report: Callable[[np.ndarray, np.ndarray, np.ndarray], None],
                     *, learn: bool, explore_goals: np.ndarray, evaluation: bool = False,
                     probe_cap: float = float("inf")) -> int:
        """Attempts from fresh episodes until ``pick`` returns no more goals and all finish.

        ``pick(k)`` gives up to k goals for idle envs; ``report(goals, success, steps)`` gets
        finished attempts. ``explore_goals`` (n,) bool: subgoals whose policies explore
        (the candidates in training). Returns the probes spent; in-flight attempts are
        abandoned once ``probe_cap`` probes are spent.
        """
        probes = 0
        self.job[:] = IDLE
        self.depth[:] = 0
        while True:
            idle = np.flatnonzero(self.job == IDLE)
            if idle.size:
                goals = np.asarray(pick(idle.size), dtype=np.int64)
                if goals.size:
                    self._start(idle[: goals.size], goals, ATTEMPT)
            active = self.job == ATTEMPT
            if not active.any():
                break
            if probes >= probe_cap or (not evaluation and self.interrupt is not None and self.interrupt()):
                break
            probes += int(active.sum())
            t = self._tick(active, np.zeros(self.B, dtype=bool), explore_goals, learn, evaluation)
            over = active & (t >= self.world.max_steps)
            finished, goals, success = self._ascend(active, over, learn and not evaluation)
            if finished.size:
                report(goals, success, t[finished])
                self.job[finished] = IDLE
        self.job[:] = IDLE
        self.depth[:] = 0
        return probes

    def sample(self, targets: list[int], n_trajectories: int, delta: int, *, learn: bool,
               n_replay: int = 0, describe: Callable[[int], dict] | None = None,
               plans: list | None = None) -> SampleOutcome:
        """Intervention sampling (docs/method.md §3) with the learned policies: a thin caller of the project's one
        sampler, :func:`hrc.sampling.sampler.sample_plans` (its docstring states the decisions).

        Each of ``n_trajectories`` trajectories achieves every one of ``targets`` in turn (any number of them;
        each reach gets at most ``max_steps`` steps, retried within it), then takes ``delta`` random actions;
        ``plans`` (a list of segment lists) replaces that default plan. Only transitions where the agent acted
        on an object are kept (synthetic worlds act on objects at every step).
        """
        from hrc.sampling.sampler import sample_plans

        if plans is None:
            plans = [[tuple(int(t) for t in targets)]] * int(n_trajectories)
        self.job[:] = IDLE
        self.depth[:] = 0
        out = sample_plans(self.world, _PolicyReacher(self, learn), plans, int(delta),
                           n_replay=n_replay, describe=describe)
        self.job[:] = IDLE
        self.depth[:] = 0
        replay = [{"layout": r["layout"], "steps": r["steps"]} for r in out.replay]
        return SampleOutcome(out.x_t, out.x_next, out.action, out.trajectories, out.reach_probes,
                             out.explore_probes, out.reached_all, replay)

    # ================================================================== jobs
    def _reset(self, envs: np.ndarray) -> None:
        obs = self.world.reset(idx=envs)
        self.obs[envs] = obs[envs]
        self.items[envs] = False
        self.h_len[envs] = 0
        self.depth[envs] = 0

    def _start(self, envs: np.ndarray, goals: np.ndarray, job: int) -> None:
        self._reset(envs)
        self.job[envs] = job
        self._push(envs, goals, np.zeros(envs.size, dtype=bool))

    # ================================================================== the stack machine
    def _push(self, envs: np.ndarray, goals: np.ndarray, test: np.ndarray) -> None:
        d = self.depth[envs]
        self.frame_goal[envs, d] = goals
        self.frame_is_higher[envs, d] = self.learner.level_of[goals] > 0
        self.frame_used[envs, d] = 0
        self.frame_testing[envs, d] = test
        self.depth[envs] = d + 1

    def _eps(self, goals: np.ndarray, test: np.ndarray, explore_goals: np.ndarray, evaluation: bool) -> np.ndarray:
        cfg = self.cfg
        if evaluation:
            return np.full(goals.size, cfg.eps_eval)
        eps = np.where(explore_goals[goals], cfg.eps_explore, cfg.eps_option)
        return np.where(test, 0.0, eps)

    def _descend(self, sel: np.ndarray, explore_goals: np.ndarray, evaluation: bool) -> None:
        """Let every higher frame on top choose an option until all tops are primitive."""
        learner, rng = self.learner, self.rng
        for _ in range(self.D):
            top = self.depth - 1
            need = np.flatnonzero(sel & (self.depth > 0) & self.frame_is_higher[self.arange, np.maximum(top, 0)])
            if need.size == 0:
                return
            d = top[need]
            g = self.frame_goal[need, d]
            lv = learner.level_of[g]
            choice = np.empty(need.size, dtype=np.int64)
            for L in np.unique(lv):
                m = lv == L
                q = learner.q_values(int(L), self.obs[need[m]], g[m])
                valid = learner.valid_options(g[m], self.items[need[m]])
                greedy = np.where(valid, q, -np.inf).argmax(1)
                rand = np.where(valid, rng.random(valid.shape), -1.0).argmax(1)
                eps = self._eps(g[m], self.frame_testing[need[m], d[m]], explore_goals, evaluation)
                choice[m] = np.where(rng.random(m.sum()) < eps, rand, greedy)
            self.frame_option[need, d] = choice
            self.frame_option_obs[need, d] = self.obs[need]
            child = np.where(choice == self.SELF, g, choice)
            test = self.frame_testing[need, d]
            if not evaluation:
                test = test | (rng.random(need.size) < self.cfg.subgoal_test_prob)
            self._push(need, child, test)
            is_self = choice == self.SELF
            self.frame_is_higher[need[is_self], d[is_self] + 1] = False  # SELF runs the level-0 policy of g

    def _tick(self, policy: np.ndarray, random: np.ndarray, explore_goals: np.ndarray, learn: bool,
              evaluation: bool) -> np.ndarray:
        """One primitive step of every env: policy envs act by their top frame, random envs uniformly."""
        learner, rng = self.learner, self.rng
        if self.interrupt is not None and self.interrupt() and (self.job == SAMPLE).any():
            raise PhaseInterrupted()
        self._descend(policy, explore_goals, evaluation)
        actions = rng.integers(0, self.world.n_actions, size=self.B)
        pol = np.flatnonzero(policy)
        top = self.depth - 1
        if pol.size:
            g = self.frame_goal[pol, top[pol]]
            q = learner.q_values(0, self.obs[pol], g)
            eps = self._eps(g, self.frame_testing[pol, top[pol]], explore_goals, evaluation)
            actions[pol] = np.where(rng.random(pol.size) < eps, actions[pol], q.argmax(1))
        prev_obs, prev_items = self.obs, self.items
        obs, items, t = self.world.step(actions)
        self.obs, self.items, self._last_actions = obs, items, actions
        if learn:
            self._store_level0(pol, g if pol.size else None, prev_obs, prev_items, actions, policy | random)
        if pol.size:
            self.frame_used[pol, top[pol]] += 1
        if learn:
            learner.train_pending(rng)
        return t

    def _store_level0(self, pol, g, prev_obs, prev_items, actions, stepped) -> None:
        cfg, items, obs = self.cfg, self.items, self.obs
        if pol.size:
            ach = items[pol, g]
            self.learner.store(0, pol.size, obs=prev_obs[pol], next_obs=obs[pol], goal=g, action=actions[pol],
                               reward=np.where(ach, 0.0, -1.0).astype(np.float32),
                               discount=np.where(ach, 0.0, cfg.gamma).astype(np.float32), next_items=items[pol])
        # history ring for hindsight relabelling
        envs = np.flatnonzero(stepped)
        H = cfg.step_limit
        p = self.h_pos[envs]
        self.h_obs[envs, p] = prev_obs[envs]
        self.h_next[envs, p] = obs[envs]
        self.h_act[envs, p] = actions[envs]
        self.h_items[envs, p] = items[envs]
        self.h_pos[envs] = (p + 1) % H
        self.h_len[envs] = np.minimum(self.h_len[envs] + 1, H)
        if not cfg.hindsight:
            return
        new = items & ~prev_items & stepped[:, None]
        if pol.size:
            new[pol, g] = False  # already stored with its real goal
        b, j = np.nonzero(new)
        if b.size == 0:
            return
        # relabel the last h_len[b] steps of env b with goal j: -1 per step, 0 (terminal) on the last
        k = np.arange(H)[None, :]
        valid = k < self.h_len[b][:, None]
        slot = (self.h_pos[b][:, None] - 1 - k) % H       # k = 0 is the newest step
        bb, ss = np.broadcast_to(b[:, None], slot.shape)[valid], slot[valid]
        jj = np.broadcast_to(j[:, None], slot.shape)[valid]
        last = np.broadcast_to(k == 0, slot.shape)[valid]
        self.learner.store(0, 0, obs=self.h_obs[bb, ss], next_obs=self.h_next[bb, ss], goal=jj,
                           action=self.h_act[bb, ss], reward=np.where(last, 0.0, -1.0).astype(np.float32),
                           discount=np.where(last, 0.0, cfg.gamma).astype(np.float32), next_items=self.h_items[bb, ss])

    def _ascend(self, sel: np.ndarray, over: np.ndarray, learn: bool):
        """Pop ended frames (cascading); store option transitions; return finished roots."""
        cfg, items = self.cfg, self.items
        done_envs, done_goals, done_success = [], [], []  # finished attempts (root frames popped)
        for _ in range(self.D + 1):
            live = sel & (self.depth > 0)
            if not live.any():
                break
            depth_idx = np.arange(self.D)[None, :]
            in_stack = depth_idx < self.depth[:, None]
            ach = items[self.arange[:, None], self.frame_goal] & in_stack
            ach_below = np.logical_or.accumulate(ach, axis=1)  # some frame at or below this depth is achieved
            top = np.maximum(self.depth - 1, 0)
            limit = np.where(self.frame_is_higher[self.arange, top], cfg.step_limit_high,
                             self.primitive_step_limit[self.frame_goal[self.arange, top]])
            end = live & (ach_below[self.arange, top] | (self.frame_used[self.arange, top] >= limit) | over)
            e = np.flatnonzero(end)
            if e.size == 0:
                break
            d = top[e]
            self.depth[e] = d
            root = d == 0
            if root.any():
                r = e[root]
                goal = self.frame_goal[r, 0]
                done_envs.append(r); done_goals.append(goal); done_success.append(items[r, goal])
            p_env, p = e[~root], d[~root] - 1
            if p_env.size:
                self._store_option(p_env, p, d[~root], learn)
                self.frame_used[p_env, p] += 1
        if done_envs:
            return np.concatenate(done_envs), np.concatenate(done_goals), np.concatenate(done_success)
        z = np.zeros(0, dtype=np.int64)
        return z, z, np.zeros(0, dtype=bool)

    def _store_option(self, envs: np.ndarray, p: np.ndarray, child_d: np.ndarray, learn: bool) -> None:
        """The option chosen at frame p has ended: one transition for p's level (HAC reward and testing)."""
        if not learn:
            return
        cfg, learner, items = self.cfg, self.learner, self.items
        g = self.frame_goal[envs, p]
        choice = self.frame_option[envs, p]
        option_goal = np.where(choice == self.SELF, g, choice)
        success = items[envs, g]
        option_ok = items[envs, option_goal]
        failed_test = self.frame_testing[envs, child_d] & ~self.frame_testing[envs, p] & ~option_ok
        reward = np.where(success, 0.0, np.where(failed_test, -float(cfg.step_limit_high), -1.0)).astype(np.float32)
        discount = np.where(success | failed_test, 0.0, cfg.gamma_high).astype(np.float32)
        lv = learner.level_of[g]
        for L in np.unique(lv):
            m = lv == L
            learner.store(int(L), int(m.sum()), obs=self.frame_option_obs[envs[m], p[m]], next_obs=self.obs[envs[m]],
                          goal=g[m], action=choice[m], reward=reward[m], discount=discount[m],
                          next_items=items[envs[m]])


class _PolicyReacher:
    """The runner as a :class:`hrc.sampling.sampler.Reacher`: reaching follows the hierarchical policies."""

    def __init__(self, runner: HierarchicalRunner, learn: bool):
        self.r, self.learn = runner, learn
        self._none = np.zeros(runner.n, dtype=bool)

    @property
    def items(self) -> np.ndarray:
        return self.r.items

    def reset_envs(self, envs: np.ndarray) -> None:
        self.r._reset(envs)
        self.r.job[envs] = SAMPLE

    def begin(self, envs: np.ndarray, targets: np.ndarray) -> None:
        self.r._push(envs, np.asarray(targets, dtype=np.int64), np.zeros(envs.size, dtype=bool))

    def step(self, reaching: np.ndarray, exploring: np.ndarray) -> np.ndarray:
        self.r._tick(reaching, exploring, self._none, self.learn, False)
        return self.r._last_actions

    def ended(self, reaching: np.ndarray, over: np.ndarray) -> np.ndarray:
        finished, _, _ = self.r._ascend(reaching, over, self.learn)
        return finished
