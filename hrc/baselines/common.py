"""What every baseline shares: its configuration, the probe accounting, periodic evaluation on
the final goal, and the run directory (the same ``curve.csv`` / ``summary.json`` /
``events.jsonl`` as ``hrc run``, so ``hrc compare`` and the app show HRC and baselines together).

Units: a *system probe* is one environment step (HRC.md §2). Training probes are the steps the
learner takes; evaluation probes (the greedy test episodes) are counted separately and never
charged to the learning curve's x-axis.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Protocol

import numpy as np

#: Success ratio whose first crossing is the headline figure (HRC.md §8).
SUCCESS_MARK = 0.5
SUMMARY_KEY_TO_MARK = "probes_to_success_0.5"


@dataclass
class BaselineConfig:
    """One baseline run. Algorithm hyperparameters live in each algorithm's own dataclass."""

    algo: str = "ppo"
    """Which baseline: one of :data:`hrc.baselines.ALGOS`."""
    env: str = "minicraft"
    """Env spec string, as for every ``--env`` (see ``hrc envs``)."""
    goal: str | None = None
    """Final-goal subgoal name; None = the env's default goal."""
    seed: int = 0
    """Seeds the env resets, the learner's networks and every random choice."""
    budget: int = 2_000_000
    """Training budget in system probes (env steps)."""
    eval_every: int = 20_000
    """Evaluate the final goal every this many training probes."""
    eval_episodes: int = 20
    """K: episodes per evaluation; the success ratio is the fraction that reached the goal."""
    stop_at_success: float | None = None
    """Stop early once an evaluation reaches this success ratio (None: spend the whole budget)."""
    torch_threads: int = 1
    """torch intra-op threads; small because the machine has 2 cores shared with the env."""
    env_options: dict[str, Any] = field(default_factory=dict)
    """Extra keyword options for ``make_env`` (e.g. ``layout="task"``)."""
    params: dict[str, Any] = field(default_factory=dict)
    """Overrides of the algorithm's own hyperparameter dataclass fields."""

    def validate(self) -> None:
        from hrc.baselines import ALGOS  # late: the registry imports the algorithms

        if self.algo not in ALGOS:
            raise ValueError(f"unknown baseline {self.algo!r}; valid: {', '.join(ALGOS)}")
        if not isinstance(self.budget, (int, np.integer)) or self.budget <= 0:
            raise ValueError(f"budget must be a positive number of system probes, got {self.budget!r}")
        if self.eval_every <= 0:
            raise ValueError(f"eval_every must be positive, got {self.eval_every!r}")
        if self.eval_episodes <= 0:
            raise ValueError(f"eval_episodes must be positive, got {self.eval_episodes!r}")
        if self.stop_at_success is not None and not 0.0 < self.stop_at_success <= 1.0:
            raise ValueError(f"stop_at_success must be in (0, 1], got {self.stop_at_success!r}")

    def make_env(self, **extra):
        """A fresh env of this run's spec and goal."""
        from hrc.envs import make_env

        options = dict(self.env_options)
        if self.goal is not None:
            options["goal"] = self.goal
        options.update(extra)
        return make_env(self.env, **options)


def apply_params(defaults, overrides: dict[str, Any]):
    """A copy of the hyperparameter dataclass ``defaults`` with ``overrides`` applied (names checked)."""
    names = {f for f in asdict(defaults)}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise ValueError(
            f"unknown {type(defaults).__name__} field(s) {unknown}; valid: {', '.join(sorted(names))}"
        )
    return type(defaults)(**{**asdict(defaults), **overrides})


class EpisodePolicy(Protocol):
    """A trained policy acting in one episode (may keep state, e.g. HAC's subgoal stack)."""

    def reset(self) -> None: ...

    def act(self, obs, info: dict) -> int: ...


def evaluate(env, policy: EpisodePolicy, episodes: int, rng: np.random.Generator) -> tuple[float, int]:
    """Run ``episodes`` test episodes; return (success ratio on the final goal, probes used).

    An episode succeeds when the goal item turns on before the env ends it.
    """
    goal = int(env.unwrapped.subgoal_graph.goal)
    successes, probes = 0, 0
    for _ in range(episodes):
        obs, info = env.reset(seed=int(rng.integers(2**31 - 1)))
        policy.reset()
        done = bool(np.asarray(info["items"])[goal])
        while not done:
            obs, _r, terminated, truncated, info = env.step(policy.act(obs, info))
            probes += 1
            if np.asarray(info["items"])[goal]:
                successes += 1
                break
            done = terminated or truncated
    return successes / episodes, probes


class RunRecorder:
    """Collects evaluations and writes the run directory in ``hrc run``'s format.

    ``curve.csv`` has one row per evaluation: ``probes`` (system probes spent learning so far;
    for a flat learner every probe is a training probe), ``training_probes`` (the same), and
    ``success``. Decision: evaluation probes are reported in the summary and the events but not
    added to ``probes``, matching the engine where evaluation is its own phase.
    """

    def __init__(self, config: BaselineConfig, out: str | Path | None, goal_name: str,
                 algo_params: dict[str, Any] | None = None):
        self.config = config
        self.out = Path(out) if out is not None else None
        self.goal_name = goal_name
        self.algo_params = algo_params or {}
        self.rows: list[dict[str, float]] = []
        self.events: list[dict[str, Any]] = []
        self.eval_probes = 0
        self.start = time.perf_counter()
        if self.out is not None:
            self.out.mkdir(parents=True, exist_ok=True)

    @property
    def wall(self) -> float:
        return time.perf_counter() - self.start

    def record(self, training_probes: int, success: float, eval_probes: int) -> None:
        """One evaluation of the final goal after ``training_probes`` learning steps."""
        self.eval_probes += eval_probes
        self.rows.append({"probes": int(training_probes), "training_probes": int(training_probes),
                          "success": float(success)})
        self.events.append({
            "kind": "Evaluated", "iteration": len(self.rows), "probes": int(training_probes),
            "probes_by_phase": {"sampling": 0, "exploration": 0, "training": int(training_probes),
                                "evaluation": int(self.eval_probes)},
            "reference_probes": int(training_probes), "wall": round(self.wall, 3),
            "goal": self.goal_name, "episodes": self.config.eval_episodes, "success": float(success),
            "eval_probes": int(eval_probes), "training_probes": int(training_probes),
        })
        self._write_partial()

    def probes_to_mark(self, mark: float = SUCCESS_MARK) -> int | None:
        for row in self.rows:
            if row["success"] >= mark:
                return int(row["probes"])
        return None

    def should_stop(self) -> bool:
        target = self.config.stop_at_success
        return target is not None and bool(self.rows) and self.rows[-1]["success"] >= target

    def summary(self, training_probes: int, reason: str) -> dict[str, Any]:
        return {
            "algo": self.config.algo,
            "config": {**asdict(self.config), "algo_params": self.algo_params},
            "env": self.config.env,
            "goal": self.goal_name,
            "seed": self.config.seed,
            SUMMARY_KEY_TO_MARK: self.probes_to_mark(),
            "final_success": self.rows[-1]["success"] if self.rows else None,
            "best_success": max((r["success"] for r in self.rows), default=None),
            "training_probes": int(training_probes),
            "total_probes": int(training_probes),
            "eval_probes": int(self.eval_probes),
            "evaluations": len(self.rows),
            "wall_seconds": round(self.wall, 3),
            "finished": reason,
        }

    def finish(self, training_probes: int, reason: str) -> dict[str, Any]:
        """Write the final files; return the summary."""
        summary = self.summary(training_probes, reason)
        self.events.append({
            "kind": "Finished", "iteration": len(self.rows), "probes": int(training_probes),
            "probes_by_phase": {"sampling": 0, "exploration": 0, "training": int(training_probes),
                                "evaluation": int(self.eval_probes)},
            "reference_probes": int(training_probes), "wall": round(self.wall, 3), "reason": reason,
        })
        if self.out is not None:
            self._write_files(summary)
        return summary

    # ------------------------------------------------------------------ files
    def _write_partial(self) -> None:
        # Keep the curve on disk as it grows, so an interrupted long run still shows its progress.
        if self.out is not None:
            self._write_curve()

    def _write_curve(self) -> None:
        lines = ["probes,training_probes,success"]
        lines += [f"{r['probes']},{r['training_probes']},{r['success']:.6g}" for r in self.rows]
        (self.out / "curve.csv").write_text("\n".join(lines) + "\n")

    def _write_files(self, summary: dict[str, Any]) -> None:
        self._write_curve()
        with open(self.out / "events.jsonl", "w") as f:
            for e in self.events:
                f.write(json.dumps(e) + "\n")
        (self.out / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")


def evaluation_schedule(config: BaselineConfig) -> Callable[[int], bool]:
    """``due(probes)``: True when the next periodic evaluation is due (every ``eval_every``)."""
    state = {"next": config.eval_every}

    def due(probes: int) -> bool:
        if probes >= state["next"]:
            while state["next"] <= probes:
                state["next"] += config.eval_every
            return True
        return False

    return due
