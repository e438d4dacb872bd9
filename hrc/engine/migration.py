"""Recorded configurations of earlier engines: converted for this one, or refused with one line.

A run folder records its configuration (``summary.json``, a checkpoint's ``state.json``, a sweep's
run folders). Settings come and go; a recording is read through :func:`migrate_config` wherever the
engine or the app would continue, replay or reuse it (checkpoints, ``hrc sweep`` resumes, benchmark
reuse, the app's replays). What it does, setting by setting (docs/method.md, "Old run folders"):

* a setting this engine no longer has, recorded at the value that is what the engine does today
  (``rank_model: "all-data"``, ``pacing: "per-candidate"``, ``zero_effect_sampling: "off"``, ...), is
  dropped: the run continues exactly;
* a setting whose recorded behaviour is expressible today is converted (``stuck_horizon: "off"`` is
  ``recovery.step_limit_growths = 0``; a switch recorded as ``auto`` is what it did in that recording);
* a setting recorded under a flat or older name (:data:`MOVED`: ``rank_rollouts``, ``recovery_rounds``,
  ``policy.horizon``, ...) moves to its group's name; a recording holding both names is refused;
* a setting added after every retired one (:data:`ADDED_LATER`) that the recording lacks is filled in with
  the behaviour the recording had (the recording is otherwise judged as if it held it);
* a setting the recording lacks ran with the behaviour it had before the setting existed:
  :data:`BEFORE_IT_EXISTED` where that is not today's default, else the default, and a retired setting
  it lacks with the value :data:`RETIRED` names (a recording holding every setting of today's engine,
  some perhaps under older names, and no retired one ran as this engine runs: it is returned with its
  names moved and nothing else changed);
* anything else (a variant this engine no longer runs) raises :class:`RetiredSetting`, one line
  naming the setting and the git tag :data:`TAG` where the engine that ran it still runs.
"""

from __future__ import annotations

import json
from typing import Any, Callable

TAG = "variants-before-cleanup"
"""The git tag of the last commit whose engine runs every retired variant (docs/method.md) but the two
pre-goal ones of :data:`LATER_TAG`."""
LATER_TAG = "pregoal-variants"
"""The git tag of the last commit whose engine runs ``pregoal_score=deepest`` and ``subset_check_activations``."""
LATER = ("pregoal_score=deepest", "subset_check_activations=")

BEFORE_IT_EXISTED: dict[str, Any] = {"recovery.episode_memory": "off", "recovery.goal_first_rounds": 0,
                                     "recovery.step_limit_growths": 0}
"""Kept settings (dotted names) whose absence from a recording means a value other than today's default:
before episode_memory the policies saw no episode memory, before goal_first_rounds the rule chose as soon
as a round ended, before the step-limit growths step limits never grew."""

ADDED_LATER: dict[str, Any] = {"ranking.blind_samplings": 0}
"""Settings added after every retired one (dotted names), with the behaviour a recording that lacks them ran
with: filled in before anything else is judged, so a recording of the engine just before them is still
complete (it ran as this engine runs with that value)."""

MOVED: dict[str, str] = {
    "rank_rollouts": "ranking.rollouts", "rank_max_enumerate": "ranking.max_enumerate",
    "tie_break": "ranking.tie_break", "oracle_activation_prob": "ranking.oracle_activation_prob",
    "recovery_rounds": "recovery.rounds", "min_improvement": "recovery.min_improvement",
    "goal_first_rounds": "recovery.goal_first_rounds", "max_stall_rounds": "recovery.max_stall_rounds",
    "empty_recovery_rounds": "recovery.empty_rounds", "empty_recovery_min_positives": "recovery.empty_min_positives",
    "empty_recovery_max_rounds": "recovery.empty_max_rounds", "empty_recovery_delta": "recovery.empty_delta",
    "episode_memory": "recovery.episode_memory", "stuck_horizon_growths": "recovery.step_limit_growths",
    "policy.horizon": "policy.step_limit", "policy.horizon_high": "policy.step_limit_high",
}
"""Settings recorded under another name (a flat top-level name, or a policy setting's older name): the old
dotted name -> this engine's. Converted by :func:`migrate_config`; ``HRCConfig.from_dict`` and ``--set``
name the new one in their refusal."""


class RetiredSetting(ValueError):
    """A recording ran with a variant this engine no longer has; the message is one line naming it and TAG."""


def _hides(saved: dict) -> bool:
    options = saved.get("env_options") if isinstance(saved.get("env_options"), dict) else {}
    env = saved.get("env") if isinstance(saved.get("env"), str) else ""
    return bool(options.get("hidden")) or "hidden=" in env


def _true_model(saved: dict) -> bool:
    return str(saved.get("rule", "")).startswith("oracle-") or saved.get("discovery") == "oracle"


def _auto(saved: dict, name: str, on: bool) -> Any:
    """A switch recorded as ``auto`` did what it resolved to in that recording: on exactly when ``on``."""
    value = saved.get(name)
    return ("on" if on else "off") if value == "auto" else value


# Each retired setting: (its value in a recording that lacks it, a check returning None when the
# recorded value is what today's engine does, else the "name=value" that cannot run here).
def _must_be(name: str, today: Any) -> Callable[[dict], str | None]:
    return lambda saved: None if saved[name] == today else f"{name}={saved[name]}"


def _zero_effect(saved: dict) -> str | None:
    switch = _auto(saved, "zero_effect_sampling", _true_model(saved))
    resamples = saved["zero_effect_resamples"]
    if switch == "off" or resamples == 0:   # on with no re-samplings never sampled IS again
        return None
    return f"zero_effect_sampling={switch} (zero_effect_resamples={resamples})"


RETIRED: dict[str, tuple[Any, Callable[[dict], str | None]]] = {
    "rank_model": ("clean-rows", _must_be("rank_model", "all-data")),
    "rank_thin_evidence": ("bic", _must_be("rank_thin_evidence", "most-specific")),
    "recovery_design": ("members", _must_be("recovery_design", "targeted")),
    "pacing": ("shared", _must_be("pacing", "per-candidate")),
    "pregoal_samplings": (0, _must_be("pregoal_samplings", 0)),
    "zero_effect_sampling": ("on", _zero_effect),
    "zero_effect_resamples": (0, lambda saved: None),   # judged with zero_effect_sampling
    "stuck_horizon": ("on", lambda saved: None),          # converted below: off is stuck_horizon_growths = 0
    "pregoal_score": ("fallback", _must_be("pregoal_score", "fallback")),
    "subset_check_activations": (0, _must_be("subset_check_activations", 0)),
}
"""The settings this engine no longer has, with the value a recording lacking them ran with (before
pacing existed the round's budget was shared; before recovery_design recoveries held the members of
IS ∪ CS; before zero_effect_sampling the count alone said whether IS was sampled again)."""

RETIRED_VALUES: dict[str, tuple[Any, ...]] = {}
"""Values of kept settings that only the engine at TAG runs."""


COMMITS = {TAG: "02bf87c", LATER_TAG: "20aed96"}
"""The commit each tag names, for a clone that has no tags."""


def retired_message(what: list[str]) -> str:
    tag = LATER_TAG if what and all(w.startswith(LATER) for w in what) else TAG
    return (f"this run was recorded with {', '.join(what)}, which this engine no longer runs; "
            f"it still runs at git tag {tag}, commit {COMMITS[tag]} (git checkout {COMMITS[tag]})")


def _get(d: dict, dotted: str) -> tuple[bool, Any]:
    """(present, value) of a dotted name in a configuration dict (``policy.horizon``, ``rank_rollouts``)."""
    group, _, name = dotted.rpartition(".")
    where = d.get(group) if group else d
    if not isinstance(where, dict) or name not in where:
        return False, None
    return True, where[name]


def _move(out: dict, old: str, new: str) -> None:
    """Move ``old`` (a dotted name) to ``new`` in ``out``, copying the groups it changes; refuse both present."""
    found, value = _get(out, old)
    if not found:
        return
    if _get(out, new)[0]:
        raise ValueError(f"the recorded configuration holds both {old} and {new} (one setting under two names)")
    old_group, _, old_name = old.rpartition(".")
    if old_group:
        out[old_group] = {k: v for k, v in out[old_group].items() if k != old_name}
    else:
        del out[old]
    group, _, name = new.rpartition(".")
    if not isinstance(out.get(group, {}), dict):
        raise ValueError(f"the recorded configuration's {group} must be an object of {group} settings, "
                         f"got {out[group]!r}")
    out[group] = {**out.get(group, {}), name: value}


def _complete(saved: dict, defaults: dict) -> bool:
    """Every top-level setting of today's HRCConfig present, and every setting of the ranking and recovery
    groups (a policy setting a recording lacks is PolicyConfig's default)."""
    return set(defaults) <= set(saved) and all(not isinstance(saved[g], dict) or set(defaults[g]) <= set(saved[g])
                                               for g in ("ranking", "recovery"))


def migrate_config(saved: dict) -> dict:
    """``saved`` (a recorded configuration, possibly of an earlier engine) as a configuration of this one:
    every field of today's HRCConfig present (each group filled), settings under older names moved,
    retired settings dropped or converted; keys this module does not know (another version's) pass
    through for the caller to judge. RetiredSetting when it cannot run, ValueError when a setting is
    recorded under two names."""
    from hrc.engine.config import GROUPS, HRCConfig   # imported here: config's from_dict names this module's TAG

    if not isinstance(saved, dict):
        raise ValueError(f"a recorded configuration must be a JSON object, got {type(saved).__name__}")
    defaults = json.loads(json.dumps(HRCConfig().to_dict()))
    bad = [f"{name}={saved[name]}" for name, values in RETIRED_VALUES.items() if saved.get(name) in values]
    out = dict(saved)
    for old, new in MOVED.items():
        _move(out, old, new)
    for dotted, value in ADDED_LATER.items():
        group, _, name = dotted.rpartition(".")
        if isinstance(out.get(group, {}), dict) and name not in out.get(group, {}):
            out[group] = {**out.get(group, {}), name: value}
    if not bad and not set(out) & set(RETIRED) and _complete(out, defaults):
        return out   # every setting of today's engine (some perhaps under older names), none retired
    for name, (absent, _) in RETIRED.items():
        out.setdefault(name, absent)
    bad = [why for _, check in RETIRED.values() if (why := check(out)) is not None] + bad
    if bad:
        raise RetiredSetting(retired_message(bad))
    recovery = out.get("recovery") if isinstance(out.get("recovery"), dict) else None
    if _auto(out, "stuck_horizon", _hides(out)) == "off":
        recovery = out["recovery"] = {**(recovery or {}), "step_limit_growths": 0}
    if recovery is not None and "episode_memory" in recovery:
        out["recovery"] = {**recovery, "episode_memory": _auto(recovery, "episode_memory", _hides(out))}
    for name in RETIRED:
        del out[name]
    result = {**defaults, **out}
    for group in GROUPS:
        if group == "policy" or not isinstance(out.get(group, {}), dict):
            continue   # the policy's settings are filled by PolicyConfig; a non-object is the caller's to refuse
        before = {n.split(".", 1)[1]: v for n, v in BEFORE_IT_EXISTED.items() if n.startswith(group + ".")}
        result[group] = {**defaults[group], **before, **out.get(group, {})}
    return result
