"""HRCConfig: every hyperparameter of a run, in one typed place (docs/method.md §3).

The loop's own settings are top-level fields; the ranking rules' (``ranking``), the recoveries'
(``recovery``) and the policies' (``policy``) are nested groups, written ``ranking.rollouts`` on the
command line and as nested objects in JSON. Reference values of the public code are quoted; where
we chose differently, the field's docstring cites the paragraph of docs/method.md §9 that says why.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields
from typing import Any

from hrc.limits import (CONFIG_MAXIMA, MAX_HIDDEN_LAYERS, MAX_HIDDEN_UNITS, POLICY_MAXIMA, RANKING_MAXIMA,
                        RECOVERY_MAXIMA, check_at_most)
from hrc.policies.config import PolicyConfig

ORACLE_DISCOVERY = "oracle"
"""Discovery name meaning "use the true graph" (tests, upper bounds)."""


def discovery_names() -> tuple[str, ...]:
    """Valid ``discovery`` values: the discovery package's methods plus ``oracle``."""
    from hrc.discovery import METHOD_NAMES   # imported here: hrc.discovery imports the engine's neighbours
    return tuple(METHOD_NAMES) + (ORACLE_DISCOVERY,)


MEMORY_MODES = ("on-failure", "on", "off")
"""Values of ``RecoveryConfig.episode_memory``. None reads the world: ``on-failure`` fires on the agent's own
evidence (a candidate whose training failed with its estimated parents held)."""

REACHABLE_TRAINING = ("all", "on-demand")
"""Values of ``HRCConfig.reachable_training``."""


def rule_names() -> tuple[str, ...]:
    from hrc.ranking import RULES
    return tuple(RULES)


def _check_ints(group: Any, prefix: str, names: tuple[str, ...], least: int) -> None:
    word = "a positive" if least > 0 else "a non-negative"
    for name in names:
        v = getattr(group, name)
        if not isinstance(v, int) or isinstance(v, bool) or v < least:
            raise ValueError(f"{prefix}{name} must be {word} integer, got {v!r}")


def _check_ratios(group: Any, prefix: str, names: tuple[str, ...]) -> None:
    for name in names:
        v = getattr(group, name)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not 0 <= v <= 1:
            raise ValueError(f"{prefix}{name} must lie in [0, 1], got {v!r}")


class _Group:
    """A nested settings group: JSON as a flat object, read with unknown names refused."""

    PREFIX = ""

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, d: dict):
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown {cls.PREFIX.rstrip('.')} setting(s) {sorted(unknown)}; valid: {sorted(known)}")
        check_setting_types(cls, d, cls.PREFIX)
        return cls(**d)


@dataclass
class RankingConfig(_Group):
    """How the ranking rules score and break ties (docs/method.md §4, ``ranking.X``)."""

    PREFIX = "ranking."

    rollouts: int = 256
    """Monte-Carlo rollouts per ECE estimate of the ranking rules."""
    max_enumerate: int = 10
    """Hybrid rule: exhaustive subset search up to this many relevant controllable subgoals, greedy beyond."""
    tie_break: str = "lowest-g"
    """Fallback when the rule's score cannot decide: ``lowest-g`` or ``first-accepted`` (docs/method.md "Ties")."""
    oracle_activation_prob: float = 0.05
    """oracle-* rules in crafting worlds: chance a random action performs a due activation (docs/method.md "The loop")."""
    blind_samplings: int = 1
    """ece/hybrid while ECE is undefined: factorial samplings (IS and a random half of CS) per held set before choosing; 0: none (docs/method.md "The blind phase")."""

    def validate(self) -> None:
        from hrc.ranking import TIE_BREAKS
        if self.tie_break not in TIE_BREAKS:
            raise ValueError(f"unknown ranking.tie_break {self.tie_break!r}; valid: {', '.join(TIE_BREAKS)}")
        _check_ints(self, self.PREFIX, ("rollouts", "max_enumerate"), 1)
        _check_ints(self, self.PREFIX, ("blind_samplings",), 0)
        _check_ratios(self, self.PREFIX, ("oracle_activation_prob",))


@dataclass
class RecoveryConfig(_Group):
    """What the loop does for candidates that keep failing and when nothing is reachable (``recovery.X``;
    docs/method.md "The loop", "Hidden EVs", "Episode memory")."""

    PREFIX = "recovery."

    rounds: int = 2
    """Failed rounds with the same estimated parents before a candidate's recovery sampling; 0 disables (docs/method.md "The loop")."""
    min_improvement: float = 0.1
    """A candidate at or below keep_threshold is kept when its ratio rose this much in the round (docs/method.md "The loop")."""
    goal_first_rounds: int = 6
    """Rounds the reachable goal trains before the rule chooses again; 0: at once (docs/method.md "The loop")."""
    max_stall_rounds: int = 3
    """Extra training (or IS sampling) rounds while CS is empty, before "controllable set empty" (docs/method.md "Sampling")."""
    empty_rounds: int = 2
    """Recovery samplings with nothing reachable, per held set, before the run ends; 0 disables them (docs/method.md "Hidden EVs")."""
    empty_min_positives: int = 20
    """Past ``empty_rounds``, recoveries go on while a subgoal has turned on fewer than this many times (docs/method.md "Hidden EVs")."""
    empty_max_rounds: int = 6
    """Cap on the recoveries with nothing reachable per held set (each 3 × samples_per_iteration episodes)."""
    empty_delta: int = 0
    """Random steps after the held set in a recovery with nothing reachable; 0: to the episode's end (docs/method.md "Hidden EVs")."""
    episode_memory: str = "on-failure"
    """The agent's record of its own operations, shown to the policies: on-failure, on or off (docs/method.md "Episode memory")."""
    step_limit_growths: int = 2
    """Doublings of a stuck candidate's own ``policy.step_limit``; 0: never (docs/method.md "Hidden EVs")."""

    def validate(self) -> None:
        _check_ints(self, self.PREFIX, ("rounds", "goal_first_rounds", "max_stall_rounds", "empty_rounds",
                                        "empty_min_positives", "empty_max_rounds", "empty_delta",
                                        "step_limit_growths"), 0)
        _check_ratios(self, self.PREFIX, ("min_improvement",))
        if self.episode_memory not in MEMORY_MODES:
            raise ValueError(f"recovery.episode_memory must be one of {', '.join(MEMORY_MODES)}, "
                             f"got {self.episode_memory!r}")


GROUPS: dict[str, type] = {"ranking": RankingConfig, "recovery": RecoveryConfig, "policy": PolicyConfig}
"""The nested settings groups of HRCConfig: field name -> its dataclass (``--set ranking.rollouts=64``)."""


@dataclass
class HRCConfig:
    """One HRC run (Algorithm 1 of docs/method.md §3)."""

    env: str = "minicraft"
    """Environment spec, as every CLI ``--env`` (``minecraft``, ``minicraft``, ``tree:b=3,d=4``, ...)."""
    env_options: dict = field(default_factory=dict)
    """Extra keyword options of the world (e.g. {"layout": "task"} for 2D-Minecraft)."""
    goal: str | None = None
    """Final goal subgoal name (None: the environment's default goal)."""
    rule: str = "hybrid"
    """Ranking rule (docs/method.md §4): random, ece, shortest-path, hybrid, or oracle-<rule>."""
    discovery: str = "ssd"
    """Causal discovery method: ssd, ssd-l0, sdi, or oracle (the true graph)."""
    seed: int = 0
    """Seed of every random choice of the run (worlds, policies, ranking ties)."""
    budget: int = 2_000_000
    """System probes (sampling + exploration + training env steps) after which the run stops; evaluation probes are counted apart."""
    num_envs: int = 64
    """Worlds stepped in parallel (one batched forward pass per step across all of them)."""
    samples_per_iteration: int = 128
    """Intervention-sampling trajectories per iteration, each achieving every IS member (reference 128; docs/method.md "Sampling")."""
    new_only_fraction: float = 0.25
    """Share of an iteration's sampling trajectories that achieve only the new intervention (docs/method.md "Sampling")."""
    delta: int = 50
    """Δ: random primitive steps after the interventions are achieved (reference: up to 50)."""
    attempts_per_iteration: int = 1000
    """Goal attempts each reachable candidate gets in an iteration's training round (reference 1000; docs/method.md "The loop")."""
    train_chunk_attempts: int = 200
    """Attempts per training step of the engine (one SubgoalsTrained + one Evaluated event each)."""
    reachable_training: str = "all"
    """What is trained once discovery names R: ``all`` (Algorithm 1) or ``on-demand`` (docs/method.md "Training on demand")."""
    success_window: int = 50
    """A candidate's success ratio is over its last this-many attempts."""
    min_attempts: int = 16
    """Attempts a candidate needs before it can be accepted (a ratio over fewer is noise)."""
    controllable_threshold: float = 0.5
    """Success ratio at which a candidate joins the controllable set (reference 0.5)."""
    keep_threshold: float = 0.4
    """At a round's end a candidate at or below this, not rising, is set aside until its parents change (reference 0.4)."""
    eval_episodes: int = 128
    """Episodes per evaluation of the final goal (counted apart); 128: standard error ≈ 0.04 at 0.5."""
    goal_target_success: float = 0.9
    """Once the goal is controllable it trains on until its evaluation reaches this (docs/method.md "The loop")."""
    goal_extra_attempts: int = 8000
    """Cap on the goal-training attempts after the goal became controllable."""
    n_replay: int = 3
    """Intervention-sampling trajectories kept in full per InterventionSampled event (for the app's replay)."""
    torch_threads: int = 1
    """torch intra-op threads (small MLPs: one thread avoids sync overhead on 2 cores)."""
    ranking: RankingConfig = field(default_factory=RankingConfig)
    """The ranking rules' settings (RankingConfig, ``ranking.X``)."""
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)
    """Recoveries, stalls, episode memory and step-limit growth (RecoveryConfig, ``recovery.X``)."""
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    """Hierarchical DQN settings (hrc.policies.config.PolicyConfig, ``policy.X``)."""

    # ------------------------------------------------------------------ checks
    def validate(self) -> None:
        """Raise ValueError naming the first bad setting (names that can be checked without building the world)."""
        check_setting_types(HRCConfig, {f.name: getattr(self, f.name) for f in fields(self)
                                        if f.name not in GROUPS})  # budget=True too
        for name, cls in GROUPS.items():
            group = getattr(self, name)
            if not isinstance(group, cls):
                raise ValueError(f"{name} must be a {cls.__name__}")
            check_setting_types(cls, {f.name: getattr(group, f.name) for f in fields(group)}, f"{name}.")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")
        if not isinstance(self.budget, int) or self.budget <= 0:
            raise ValueError(f"budget must be a positive number of system probes, got {self.budget!r}")
        rules = rule_names()
        if self.rule not in rules:
            raise ValueError(f"unknown rule {self.rule!r}; valid: {', '.join(rules)}")
        methods = discovery_names()
        if self.discovery not in methods:
            raise ValueError(f"unknown discovery method {self.discovery!r}; valid: {', '.join(methods)}")
        if not isinstance(self.env, str) or not self.env:
            raise ValueError(f"env must be a non-empty spec string, got {self.env!r}")
        if not isinstance(self.env_options, dict):
            raise ValueError(f"env_options must be a dict, got {self.env_options!r}")
        from hrc.envs.specs import check_env_options
        check_env_options(self.env, self.env_options)   # known world options, values checked as a spec's
        _check_ints(self, "", ("num_envs", "samples_per_iteration", "delta", "attempts_per_iteration",
                               "train_chunk_attempts", "success_window", "eval_episodes", "torch_threads"), 1)
        _check_ints(self, "", ("min_attempts", "goal_extra_attempts", "n_replay"), 0)
        _check_ratios(self, "", ("controllable_threshold", "keep_threshold", "goal_target_success",
                                 "new_only_fraction"))
        if self.reachable_training not in REACHABLE_TRAINING:
            raise ValueError(f"unknown reachable_training {self.reachable_training!r}; "
                             f"valid: {', '.join(REACHABLE_TRAINING)}")
        if self.keep_threshold > self.controllable_threshold:
            raise ValueError(f"keep_threshold ({self.keep_threshold}) must not exceed controllable_threshold "
                             f"({self.controllable_threshold})")
        self.ranking.validate()
        self.recovery.validate()
        self.policy.validate()
        check_maxima(self)

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict:
        d: dict[str, Any] = {f.name: getattr(self, f.name) for f in fields(self)}
        for name in GROUPS:
            d[name] = getattr(self, name).to_dict()
        d["env_options"] = dict(self.env_options)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "HRCConfig":
        if not isinstance(d, dict):
            raise ValueError(f"a configuration must be a JSON object, got {type(d).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        from hrc.engine.migration import COMMITS, LATER, LATER_TAG, MOVED, RETIRED, TAG
        if unknown & set(RETIRED):
            names = sorted(unknown & set(RETIRED))
            tag = LATER_TAG if all(f"{n}={d[n]}".startswith(LATER) for n in names) else TAG
            raise ValueError(f"{', '.join(names)}: not a setting of this engine (the variant runs at git tag "
                             f"{tag}, commit {COMMITS[tag]}); valid: {sorted(known)}")
        if unknown & set(MOVED):
            names = sorted(unknown & set(MOVED))
            raise ValueError(f"unknown setting(s) {names}: this engine names them "
                             f"{', '.join(MOVED[n] for n in names)}")
        if unknown:
            raise ValueError(f"unknown setting(s) {sorted(unknown)}; valid: {sorted(known)}")
        d = dict(d)
        check_setting_types(cls, {k: v for k, v in d.items() if k not in GROUPS})
        for name, group in GROUPS.items():
            if name not in d or isinstance(d[name], group):
                continue
            if not isinstance(d[name], dict):
                raise ValueError(f"{name} must be an object of {name} settings, got {d[name]!r}")
            if name == "policy":
                renamed = sorted(k for k in d[name] if f"policy.{k}" in MOVED)
                if renamed:
                    raise ValueError(f"unknown policy setting(s) {renamed}: this engine names them "
                                     f"{', '.join(MOVED['policy.' + k] for k in renamed)}")
                check_setting_types(PolicyConfig, d[name], "policy.")
            d[name] = group.from_dict(d[name])
        cfg = cls(**d)
        cfg.validate()
        return cfg

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)


def _type_error(name: str, want: str, value: Any) -> ValueError:
    return ValueError(f"{name} must be {want}, got {value!r}")


def check_setting_types(cls, d: dict, prefix: str = "") -> None:
    """Each value of ``d`` must have the type of its field's default, before any comparison.

    ``--set budget=true`` (a bool for an int), ``policy.lr=nan`` (the string "nan", or a
    non-finite float), ``seed=1.5`` and a list where a number belongs are refused with one
    line naming the setting; validate() then checks the ranges. The nested groups are
    checked by their own call, with their prefix.
    """
    defaults = cls()
    for f in fields(cls):
        if f.name not in d or f.name in GROUPS:
            continue
        name, v, default = prefix + f.name, d[f.name], getattr(defaults, f.name)
        if isinstance(default, bool):
            if not isinstance(v, bool):
                raise _type_error(name, "true or false", v)
        elif isinstance(default, int):
            if not isinstance(v, int) or isinstance(v, bool):
                raise _type_error(name, "an integer", v)
        elif isinstance(default, float):
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise _type_error(name, "a finite number", v)
        elif isinstance(default, str):
            if not isinstance(v, str):
                raise _type_error(name, "a string", v)
        elif default is None:  # goal: a name, or an index
            if v is not None and not isinstance(v, str) and not (isinstance(v, int) and not isinstance(v, bool)):
                raise _type_error(name, "a name", v)
        elif isinstance(default, dict):
            if not isinstance(v, dict):
                raise _type_error(name, "an object", v)
        elif isinstance(default, tuple):  # policy.hidden
            if not isinstance(v, (list, tuple)) or not all(isinstance(h, int) and not isinstance(h, bool) for h in v):
                raise _type_error(name, "a list of integers", v)


def check_maxima(cfg: "HRCConfig") -> None:
    """The upper bounds of hrc.limits, stated in the error (the lower ones are validate()'s)."""
    for group, maxima in (("", CONFIG_MAXIMA), ("ranking", RANKING_MAXIMA), ("recovery", RECOVERY_MAXIMA),
                          ("policy", POLICY_MAXIMA)):
        owner = getattr(cfg, group) if group else cfg
        for name, limit in maxima.items():
            check_at_most(getattr(owner, name), limit, f"{group}.{name}" if group else name)
    hidden = tuple(cfg.policy.hidden)
    check_at_most(len(hidden), MAX_HIDDEN_LAYERS, "the number of policy.hidden layers")
    for h in hidden:
        check_at_most(h, MAX_HIDDEN_UNITS, "a policy.hidden layer width")
