"""Recorded configurations of earlier engines (hrc.engine.migration): converted where today's engine does
the same, refused with one line naming the setting and the git tag where it still runs."""

import json
from pathlib import Path

import pytest

from hrc.engine import HRCConfig, HRCEngine
from hrc.engine.config import RankingConfig
from hrc.engine.checkpoint import CHECKPOINT_VERSION, CheckpointError
from hrc.engine.migration import LATER_TAG, MOVED, TAG, RetiredSetting, migrate_config
from tests.engine_fixtures import small

REPO = Path(__file__).resolve().parents[1]
# a recorded configuration with every retired setting at the behaviour the engine keeps
TODAYS_RETIRED = {"rank_model": "all-data", "rank_thin_evidence": "most-specific", "recovery_design": "targeted",
                  "pacing": "per-candidate", "pregoal_samplings": 0, "zero_effect_sampling": "off",
                  "zero_effect_resamples": 3, "stuck_horizon": "on", "pregoal_score": "fallback",
                  "subset_check_activations": 0}


NEWER_THAN_FLAT = {"ranking": {"blind_samplings"}}
"""Group settings added after the flat layout: a flat recording lacks them."""


def flat(config: dict) -> dict:
    """``config`` (this engine's, as JSON) in the flat layout of version 1 to 3 recordings: every setting
    of MOVED under its flat or older name."""
    out = json.loads(json.dumps(config))
    for old, new in MOVED.items():
        group, name = new.split(".")
        value = out[group].pop(name)
        old_group, _, old_name = old.rpartition(".")
        (out[old_group] if old_group else out)[old_name] = value
    for group in ("ranking", "recovery"):
        # what is left is newer than the flat layout (a flat recording cannot hold it)
        assert set(out.pop(group)) <= NEWER_THAN_FLAT.get(group, set())
    return out


def recorded(**kw) -> dict:
    return {**flat(json.loads(HRCConfig().to_json())), **TODAYS_RETIRED, **kw}


def test_a_flat_recording_moves_into_the_groups_and_a_grouped_one_is_kept():
    today = json.loads(HRCConfig().to_json())
    old = flat(today)
    assert "rank_rollouts" in old and "horizon" in old["policy"] and "ranking" not in old
    # every setting, under its older name; the flat layout predates ranking.blind_samplings, so it ran without
    assert migrate_config(old) == without_blind_samplings()
    assert migrate_config(today) == today
    tuned = migrate_config({**old, "rank_rollouts": 64, "policy": {**old["policy"], "horizon": 30}})
    assert tuned["ranking"]["rollouts"] == 64 and tuned["policy"]["step_limit"] == 30
    assert "horizon" not in tuned["policy"] and "rank_rollouts" not in tuned
    HRCConfig.from_dict(tuned).validate()
    with pytest.raises(ValueError, match="both rank_rollouts and ranking.rollouts"):
        migrate_config({**today, "rank_rollouts": 64})


def test_a_new_run_naming_a_moved_setting_is_told_its_name():
    with pytest.raises(ValueError, match="this engine names them ranking.rollouts"):
        HRCConfig.from_dict({"rank_rollouts": 64})
    with pytest.raises(ValueError, match="this engine names them policy.step_limit"):
        HRCConfig.from_dict({"policy": {"horizon": 30}})


def without_blind_samplings() -> dict:
    """Today's configuration as an engine before ranking.blind_samplings ran it (that setting at 0)."""
    today = json.loads(HRCConfig().to_json())
    return {**today, "ranking": {**today["ranking"], "blind_samplings": 0}}


def test_retired_settings_at_todays_behaviour_are_dropped():
    assert migrate_config(recorded()) == without_blind_samplings()
    # a switch that was on with no re-samplings never sampled IS again: that is today's engine too
    assert migrate_config(recorded(zero_effect_sampling="on", zero_effect_resamples=0)) == without_blind_samplings()


def test_expressible_settings_are_converted():
    # stuck_horizon off did what recovery.step_limit_growths = 0 does
    assert migrate_config(recorded(stuck_horizon="off"))["recovery"]["step_limit_growths"] == 0
    # auto switches did what they resolved to in that recording: on exactly when the world hid EVs
    hiding = migrate_config(recorded(stuck_horizon="auto", episode_memory="auto", env_options={"hidden": ["stone"]}))
    plain = migrate_config(recorded(stuck_horizon="auto", episode_memory="auto"))
    assert (hiding["recovery"]["step_limit_growths"], hiding["recovery"]["episode_memory"]) == (2, "on")
    assert (plain["recovery"]["step_limit_growths"], plain["recovery"]["episode_memory"]) == (0, "off")
    HRCConfig.from_dict(plain).validate()


def test_a_setting_the_recording_lacks_runs_as_it_ran_before_the_setting_existed():
    old = recorded()
    for name in ("episode_memory", "goal_first_rounds", "stuck_horizon_growths"):
        del old[name]
    got = migrate_config(old)["recovery"]
    assert (got["episode_memory"], got["goal_first_rounds"], got["step_limit_growths"]) == ("off", 0, 0)


@pytest.mark.parametrize("change, named", [
    (dict(rank_model="clean-rows"), "rank_model=clean-rows"),
    (dict(rank_thin_evidence="bic"), "rank_thin_evidence=bic"),
    (dict(recovery_design="members"), "recovery_design=members"),
    (dict(pacing="shared"), "pacing=shared"),
    (dict(pregoal_samplings=2), "pregoal_samplings=2"),
    (dict(pregoal_score="frontier"), "pregoal_score=frontier"),
    (dict(pregoal_score="deepest"), "pregoal_score=deepest"),
    (dict(subset_check_activations=10), "subset_check_activations=10"),
    (dict(zero_effect_sampling="on"), "zero_effect_sampling=on"),
    # auto was on for the oracle rules: with re-samplings left it sampled IS again
    (dict(zero_effect_sampling="auto", rule="oracle-hybrid"), "zero_effect_sampling=on"),
])
def test_a_variant_that_no_longer_runs_is_refused_with_one_line_naming_it_and_the_tag(change, named):
    with pytest.raises(RetiredSetting) as e:
        migrate_config(recorded(**change))
    msg = str(e.value)
    tag = LATER_TAG if named.startswith(("pregoal_score=deepest", "subset_check")) else TAG
    assert named in msg and f"git tag {tag}" in msg and "\n" not in msg


def test_a_recording_from_before_a_retired_setting_is_judged_by_what_it_ran_with():
    # before recovery_design existed recoveries held the members of IS ∪ CS; before pacing, the round's
    # budget was shared: neither runs here
    old = recorded()
    del old["recovery_design"], old["pacing"]
    with pytest.raises(RetiredSetting, match="recovery_design=members, pacing=shared"):
        migrate_config(old)


def test_a_new_run_asking_for_a_retired_setting_is_told_where_it_runs():
    with pytest.raises(ValueError, match=f"pacing: not a setting of this engine .*git tag {TAG}"):
        HRCConfig.from_dict({"pacing": "shared"})


def old_checkpoint(tmp_path, version: int = 2, **retired) -> Path:
    """A checkpoint of today's engine rewritten as ``version`` recorded it: a flat configuration, the loop
    state's older field names and, for version 2, the retired settings in its configuration and the
    retired loop-state fields, empty."""
    eng = HRCEngine(small())
    eng.run("intervention")
    ck = eng.save(tmp_path / "ck")
    state = json.loads((ck / "state.json").read_text())
    state["version"] = version
    state["config"] = flat(state["config"])
    state["candidates"], state["horizons"] = state.pop("reachable"), state.pop("step_limits")
    if version == 2:
        state["config"].update({**TODAYS_RETIRED, **retired})
        state.update(pregoal_samplings_used=[], pregoal_sampling_due=False, zero_effect_resamples_used=[])
    (ck / "state.json").write_text(json.dumps(state))
    return ck


@pytest.mark.parametrize("version", [2, 3])
def test_an_older_checkpoint_at_todays_behaviour_resumes_exactly(tmp_path, version):
    ck = old_checkpoint(tmp_path, version)
    back = HRCEngine.load(ck)
    before = small(ranking=RankingConfig(rollouts=32, blind_samplings=0))   # older checkpoints ran without it
    assert back.config == before
    whole = HRCEngine(before)
    whole.run("end")
    back.run("end")

    def stream(events):
        return [{k: v for k, v in e.to_dict().items() if k not in ("wall", "fit_seconds")} for e in events]

    assert stream(back.events) == stream(whole.events)
    back.save(tmp_path / "again")
    assert json.loads((tmp_path / "again" / "state.json").read_text())["version"] == CHECKPOINT_VERSION == 4


def test_a_version_2_checkpoint_of_a_retired_variant_is_refused_and_left_as_it_is(tmp_path):
    ck = old_checkpoint(tmp_path, recovery_design="members")
    before = (ck / "state.json").read_bytes()
    with pytest.raises(CheckpointError) as e:
        HRCEngine.load(ck)
    assert "recovery_design=members" in str(e.value) and TAG in str(e.value) and "\n" not in str(e.value)
    assert (ck / "state.json").read_bytes() == before


def test_sweep_resume_and_benchmark_reuse_read_recordings_through_the_migration():
    from hrc.provenance import config_differences, run_mismatch
    today = json.loads(small().to_json())
    assert config_differences(today, {**today, **TODAYS_RETIRED}) == []       # a sweep folder continues
    summary = {"config": {**today, **TODAYS_RETIRED, "rank_model": "clean-rows"}, "code_version": "x"}
    why = run_mismatch(summary, today, want_code="x")                          # a benchmark reruns it
    assert "rank_model=clean-rows" in why and TAG in why


def test_app_replays_read_recordings_through_the_migration():
    from app.branching import BranchError, engine_config
    today = json.loads(small().to_json())
    assert engine_config({**today, **TODAYS_RETIRED, "from_another_version": 1}) == small()
    with pytest.raises(BranchError, match=f"pacing=shared.*{TAG}"):
        engine_config({**today, "pacing": "shared"})


def test_the_method_notes_name_the_tag():
    assert f"`{TAG}`" in (REPO / "docs" / "method.md").read_text(encoding="utf-8")
