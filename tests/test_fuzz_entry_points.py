"""Property-based fuzz of the entry points that take free-form values (``--set`` values of every type, the
config fields of an uploaded run, sweep folders edited between resumes): whatever the value, the
entry point accepts it or raises one clean ValueError (exit code 2 at the CLI boundary); never
another exception, never a hang. Derandomized (same cases every run); ``HRC_FUZZ_RANDOM=1``
explores new ones.

Case count: :data:`CASES` (sum of the tests' ``max_examples``).
"""

from __future__ import annotations

import argparse
import io
import json
import os
import zipfile
from dataclasses import fields
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrc.engine.config import GROUPS, HRCConfig
from hrc.policies.config import PolicyConfig

EXAMPLES = {"set_config": 350, "set_policy": 250, "upload_config": 450, "sweep_json": 250, "sweep_table": 250}
CASES = sum(EXAMPLES.values())
"""1,550 generated cases in all."""
assert CASES >= 1500
RANDOM = os.environ.get("HRC_FUZZ_RANDOM", "") not in ("", "0")

CONFIG_KEYS = sorted(f.name for f in fields(HRCConfig) if f.name != "policy")
GROUP_KEYS = [f"{g}.{f.name}" for g, cls in GROUPS.items() if g != "policy" for f in fields(cls)]
POLICY_KEYS = sorted(f.name for f in fields(PolicyConfig))


def fuzz(name: str):
    return settings(max_examples=EXAMPLES[name], deadline=None, derandomize=not RANDOM, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture])


def clean(fn, *args):
    """A result, or a ValueError with a one-line message; anything else fails the test."""
    try:
        return fn(*args)
    except ValueError as e:
        assert str(e).strip(), f"empty message from {fn.__name__}"
        return None


# JSON values of every type, the edges included: huge, negative, non-finite (as Python floats),
# nested, empty, strings that look like numbers or paths.
SCALARS = st.one_of(
    st.none(), st.booleans(), st.integers(-2**70, 2**70), st.sampled_from([0, 1, -1, 2**63, 10**12, 10**308]),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e308, -0.0, 5e-324, 0.5, 1.5]),
    st.text(max_size=12), st.sampled_from(["abc", "nan", "1e999", "../../etc", "/etc/passwd", "recipes:/etc/passwd",
                                           "graph:/etc/hosts", "tree:b=2,d=2", "on", "auto", ""]))
VALUES = st.recursive(SCALARS, lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=6), c, max_size=4),
                      max_leaves=12)
RAW_TEXT = st.one_of(VALUES.map(lambda v: json.dumps(v)), st.text(max_size=30),
                     st.integers(1, 3000).map(lambda n: "[" * n + "]" * n),
                     st.sampled_from(["NaN", "Infinity", "-Infinity", "1e999", "{", "[1,", '{"rng": 5}']))


def build(items: list[str]):
    from hrc.engine.cli import build_config
    args = argparse.Namespace(config=None, env="tree:b=2,d=2", goal=None, layout=None, rule=None, discovery=None,
                              seed=None, budget=None, hidden=None, set=items)
    return build_config(args)


@fuzz("set_config")
@given(key=st.sampled_from(CONFIG_KEYS + GROUP_KEYS + ["policy", "env_options"]), text=RAW_TEXT)
def test_set_any_config_value(key, text):
    # the function hrc run and hrc sweep build every configuration with, then its validation
    cfg = clean(build, [f"{key}={text}"])
    if cfg is not None:
        cfg.validate()


@fuzz("set_policy")
@given(key=st.sampled_from(POLICY_KEYS), text=RAW_TEXT)
def test_set_any_policy_value(key, text):
    cfg = clean(build, [f"policy.{key}={text}"])
    if cfg is not None:
        cfg.validate()


# ------------------------------------------------------------------ uploads
def run_zip(summary_text: str) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("run/events.jsonl", json.dumps({"kind": "RunStarted", "iteration": 0, "probes": 0}) + "\n")
        zf.writestr("run/summary.json", summary_text)
    return buf.getvalue()


@fuzz("upload_config")
@given(key=st.sampled_from(CONFIG_KEYS + ["policy", "env"]), value=VALUES, top=st.booleans())
def test_uploaded_config_fields(key, value, top, tmp_path_factory):
    # extraction validates the summary's configuration and every world spec before anything reads it
    from app.runs import SERVER_PATH_REFUSED, RunError, extract_run_zip, remove_upload

    base = HRCConfig().to_dict()
    summary = {"config": base, key: value} if top else {"config": {**base, key: value}}
    try:
        text = json.dumps(summary)
    except ValueError:
        return
    parent = tmp_path_factory.mktemp("up")
    try:
        folder = extract_run_zip(run_zip(text), "fuzz.zip", parent=parent)
    except RunError as e:
        assert str(e).startswith("fuzz.zip")
        if key == "env" and isinstance(value, str) and value.split(":")[0] in ("recipes", "graph") and ":" in value:
            # a file spec: the one message, the same whether the path exists on the server or not
            assert SERVER_PATH_REFUSED in str(e) or "needs a file path" in str(e), str(e)
        return
    saved = json.loads((folder / "summary.json").read_text())
    env = (saved.get("config") or {}).get("env")
    assert not (isinstance(env, str) and "/etc/" in env), "a server path survived the upload"
    remove_upload(folder)


# ------------------------------------------------------------------ sweep folders
def test_sweep_folder_fixture_is_valid():
    from hrc.sweep.runner import _is_sweep_spec
    assert _is_sweep_spec({"worlds": ["tree:b=2,d=2"], "rules": ["random"], "seeds": [0], "settings": []})


@fuzz("sweep_json")
@given(spec=st.one_of(VALUES, st.fixed_dictionaries({"worlds": VALUES, "rules": VALUES, "seeds": VALUES,
                                                     "discovery": VALUES, "budget": VALUES, "settings": VALUES})),
       raw=st.booleans())
def test_sweep_json_edited(spec, raw, tmp_path_factory):
    from hrc.sweep.runner import SweepSpec, _check_spec_file

    out = tmp_path_factory.mktemp("sw")
    text = json.dumps(spec) if raw else json.dumps({"format": "hrc-sweep", "spec": spec})
    (out / "sweep.json").write_text(text)
    clean(_check_spec_file, SweepSpec(worlds=("tree:b=2,d=2",), rules=("random",), seeds=(0,)), out)


@fuzz("sweep_table")
@given(rows=st.one_of(VALUES, st.lists(st.one_of(VALUES, st.fixed_dictionaries(
    {"world": VALUES, "rule": VALUES, "seed": VALUES, "run": VALUES})), max_size=4)),
       deep=st.integers(0, 2000))
def test_sweep_table_edited(rows, deep, tmp_path_factory):
    from hrc.sweep.table import read_sweep, table_rows, write_table

    out = tmp_path_factory.mktemp("tb")
    data = {"format": "hrc-sweep-table", "rows": rows}
    text = json.dumps(data) if deep < 1000 else "[" * deep + "]" * deep
    (out / "table.json").write_text(text)
    got = clean(table_rows, out)
    if got is not None:
        clean(write_table, out, got.values())
        clean(read_sweep, out)
