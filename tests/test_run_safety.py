"""Run folders are safe: one writer at a time, validation before any write,
checkpoints only at phase boundaries and atomic, and resume exact after SIGINT, SIGTERM and SIGKILL."""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from hrc.cli import main as hrc_main
from hrc.engine import HRCConfig, HRCEngine
from hrc.engine.checkpoint import CheckpointError, _sha256
from hrc.engine.locks import FolderLock
from hrc.engine.recording import run_summary
from hrc.engine.runs import load_run, to_jsonable

ROOT = Path(__file__).resolve().parent.parent
TUNING = {"num_envs": 16, "samples_per_iteration": 16, "delta": 10, "attempts_per_iteration": 200,
          "train_chunk_attempts": 100, "eval_episodes": 16, "goal_extra_attempts": 200}
RANKING = {"rollouts": 32}
POLICY = {"replay_capacity": 20000, "replay_capacity_high": 5000}


def run_args(env: str, budget: int = 30000) -> list[str]:
    args = ["--env", env, "--discovery", "oracle", "--rule", "hybrid", "--seed", "1", "--budget", str(budget), "--quiet"]
    for k, v in TUNING.items():
        args += ["--set", f"{k}={v}"]
    for k, v in RANKING.items():
        args += ["--set", f"ranking.{k}={v}"]
    for k, v in POLICY.items():
        args += ["--set", f"policy.{k}={v}"]
    return args


def config(env: str, budget: int = 30000) -> HRCConfig:
    return HRCConfig.from_dict({"env": env, "discovery": "oracle", "rule": "hybrid", "seed": 1, "budget": budget,
                                **TUNING, "ranking": dict(RANKING), "policy": dict(POLICY)})


def cli(argv, capsys) -> tuple[int, str]:
    rc = hrc_main(argv)
    return rc, capsys.readouterr().err


def strip_events(events) -> list[dict]:
    return [{k: v for k, v in e.items() if k not in ("wall", "fit_seconds")} for e in events]


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file of a run folder but the lock file (which records the last locker's pid)."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != ".lock"}


@pytest.fixture(scope="module")
def paused_run(tmp_path_factory) -> Path:
    """A tree run paused after its first iteration (it has a checkpoint to resume)."""
    out = tmp_path_factory.mktemp("paused") / "run"
    assert hrc_main(["run", *run_args("tree:b=2,d=3"), "--max-probes", "700", "--out", str(out)]) == 0
    return out


@pytest.fixture
def run_copy(paused_run, tmp_path) -> Path:
    dst = tmp_path / "run"
    shutil.copytree(paused_run, dst)
    return dst


# ----------------------------------------------------------------------------------------- locks
def test_second_writer_is_refused_and_the_lock_dies_with_its_process(run_copy, capsys):
    # another process holds the folder (as a running `hrc run` would); it is SIGKILLed afterwards
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from hrc.engine.locks import FolderLock; "
                               "FolderLock(sys.argv[1]).acquire(); print('locked', flush=True); time.sleep(120)",
                               str(run_copy)], stdout=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        assert holder.stdout.readline().strip() == "locked"
        before = snapshot(run_copy)
        rc, err = cli(["run", "--resume", str(run_copy), "--quiet"], capsys)
        # one line naming the folder and the holder's pid; nothing interleaved into the folder
        assert rc == 2 and err.count("\n") == 1
        assert str(run_copy) in err and f"pid {holder.pid}" in err
        assert snapshot(run_copy) == before
    finally:
        holder.kill()
        holder.wait()
    # the kernel dropped the lock with the killed process: the folder can be written again
    with FolderLock(run_copy):
        pass


def test_lock_is_reentrant_in_one_process(tmp_path):
    # `hrc run` locks the folder and its RunWriter locks it again: one process never blocks itself
    with FolderLock(tmp_path / "r"):
        with FolderLock(tmp_path / "r"):
            pass
        assert (tmp_path / "r" / ".lock").read_text().strip() == str(os.getpid())


# ----------------------------------------------------------------------------------------- cost --out
def test_cost_out_refuses_an_hrc_run_folder(run_copy, capsys):
    before = snapshot(run_copy)
    rc, err = cli(["cost", "--family", "tree", "--sizes", "2", "--graphs", "1", "--rules", "random",
                   "--workers", "1", "--out", str(run_copy)], capsys)
    assert rc == 2 and "holds no cost sweep" in err and err.count("\n") == 1
    assert snapshot(run_copy) == before  # summary.json never overwritten (with a NaN or anything else)
    assert json.loads((run_copy / "summary.json").read_text())["config"]["env"] == "tree:b=2,d=3"


# ----------------------------------------------------------------------------------------- bad values
def _edit_state(folder: Path, edit) -> None:
    p = folder / "checkpoint" / "state.json"
    state = json.loads(p.read_text())
    edit(state)
    p.write_text(json.dumps(state))


def _edit_arrays(folder: Path, edit) -> None:
    """Change arrays.npz and re-record its checksum: a checkpoint that parses and verifies but holds wrong values."""
    ck = folder / "checkpoint"
    with np.load(ck / "arrays.npz") as z:
        arrays = {k: z[k] for k in z.files}
    edit(arrays)
    np.savez(ck / "arrays.npz", **arrays)
    _rehash(ck, "arrays.npz")


def _edit_torch(folder: Path, edit) -> None:
    ck = folder / "checkpoint"
    state = torch.load(ck / "torch.pt", weights_only=True)
    edit(state)
    torch.save(state, ck / "torch.pt")
    _rehash(ck, "torch.pt")


def _rehash(ck: Path, name: str) -> None:
    state = json.loads((ck / "state.json").read_text())
    state["files"][name] = {"bytes": (ck / name).stat().st_size, "sha256": _sha256(ck / name)}
    (ck / "state.json").write_text(json.dumps(state))


def _edit_events(folder: Path, edit) -> None:
    ck = folder / "checkpoint"
    events = [json.loads(line) for line in (ck / "events.jsonl").read_text().splitlines()]
    edit(events)
    (ck / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in events))
    _rehash(ck, "events.jsonl")


BAD_CHECKPOINTS = {
    "bad phase name": (lambda f: _edit_state(f, lambda s: s.update(phase="dance")), "phase 'dance'"),
    "out-of-range hierarchy index": (lambda f: _edit_state(f, lambda s: s["hierarchy"].update({"0": [99]})),
                                     "not a subgoal index"),
    "hierarchy cycle": (lambda f: _edit_state(f, lambda s: s["hierarchy"].update({"0": [1], "1": [0]})), "cycle"),
    "negative probes": (lambda f: _edit_state(f, lambda s: s["probes"].update(training=-5)), "must be ≥ 0"),
    "probes that disagree with the event log": (
        lambda f: _edit_state(f, lambda s: s["probes"].update(training=s["probes"]["training"] + 5)),
        "cannot resume exactly"),
    "wrong replay shape": (lambda f: _edit_arrays(f, lambda a: a.update({"replay0.obs": a["replay0.obs"][:, :2]})),
                           "replay0.obs has shape"),
    "replay action out of range": (lambda f: _edit_arrays(f, lambda a: a["replay0.action"].__setitem__(0, 999)),
                                   "outside"),
    "huge level count": (lambda f: _edit_torch(f, lambda t: t.update(n_levels=torch.tensor(10 ** 9))), "n_levels"),
    "an event with a text probe count": (lambda f: _edit_events(f, lambda evs: evs[-1].update(probes="many")),
                                         "probes must be an integer"),
    "data changed after its save": (lambda f: (f / "checkpoint" / "events.jsonl").write_text("\n"), "checksum"),
}


@pytest.mark.parametrize("case", list(BAD_CHECKPOINTS))
def test_checkpoint_with_wrong_values_gets_one_line_and_the_folder_is_untouched(run_copy, capsys, case):
    damage, message = BAD_CHECKPOINTS[case]
    damage(run_copy)
    before = snapshot(run_copy)
    rc, err = cli(["run", "--resume", str(run_copy), "--quiet"], capsys)
    assert rc == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err and message in err, err
    assert snapshot(run_copy) == before  # events.jsonl, curve.csv, summary.json, checkpoint: as they were


# ----------------------------------------------------------------------------------------- nothing written
def test_a_run_that_fails_validation_writes_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    rc, err = cli(["run", *run_args("minicraft"), "--goal", "pizza", "--out", str(out)], capsys)
    assert rc == 2 and "pizza" in err
    assert not out.exists()  # no stubs: the corrected rerun is not told the folder "already holds a run"
    rc, err = cli(["run", *run_args("tree:b=2,d=2"), "--max-probes", "100", "--out", str(out)], capsys)
    assert rc == 0, err
    assert (out / "checkpoint" / "state.json").is_file()


def test_empty_stubs_do_not_block_a_new_run(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "events.jsonl").write_text("")
    (out / "curve.csv").write_text("probes,training_probes,success\n")
    rc, err = cli(["run", *run_args("tree:b=2,d=2"), "--max-probes", "100", "--out", str(out)], capsys)
    assert rc == 0, err
    assert load_run(out, allow_partial=True).events


# ----------------------------------------------------------------------------------------- run folders
def test_resume_with_another_out_is_refused(run_copy, tmp_path, capsys):
    other = tmp_path / "elsewhere"
    before = snapshot(run_copy)
    rc, err = cli(["run", "--resume", str(run_copy), "--out", str(other), "--quiet"], capsys)
    assert rc == 2 and "--out" in err and "cannot be combined with --resume" in err
    assert not other.exists() and snapshot(run_copy) == before
    rc, err = cli(["run", "--resume", str(run_copy), "--rule", "random", "--quiet"], capsys)
    assert rc == 2 and "--rule" in err  # a resumed run keeps its configuration: said, not silently ignored


def test_full_disk_keeps_the_previous_checkpoint_and_the_run_resumes(run_copy, monkeypatch, capsys):
    import hrc.engine.checkpoint as ck_module

    engine = HRCEngine.load(run_copy)
    engine.step()
    real_savez = ck_module.np.savez

    def full_disk(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(ck_module.np, "savez", full_disk)
    before = snapshot(run_copy)
    with pytest.raises(CheckpointError, match="No space left on device; the previous checkpoint was kept"):
        engine.save(run_copy / "checkpoint")
    monkeypatch.setattr(ck_module.np, "savez", real_savez)
    # no half-written checkpoint.tmp is left, the old checkpoint is whole, and the run resumes from it
    assert not (run_copy / "checkpoint.tmp").exists()
    assert snapshot(run_copy) == before
    rc, err = cli(["run", "--resume", str(run_copy), "--quiet"], capsys)
    assert rc == 0, err


def test_a_disk_that_fills_mid_run_loses_nothing_and_the_run_resumes_exactly(tmp_path, monkeypatch, capsys):
    from hrc.engine.runs import RunWriter

    out = tmp_path / "run"
    real_event, written = RunWriter.event, []

    def filling_disk(self, ev):
        if len(written) == 7:
            raise OSError(errno.ENOSPC, "No space left on device")
        written.append(ev)
        return real_event(self, ev)

    monkeypatch.setattr(RunWriter, "event", filling_disk)
    with pytest.raises(OSError, match="No space left"):
        hrc_main_args(["run", *run_args("tree:b=2,d=3"), "--out", str(out)])
    monkeypatch.setattr(RunWriter, "event", real_event)
    rc, err = cli(["run", "--resume", str(out), "--quiet"], capsys)
    assert rc == 0, err
    whole = HRCEngine(config("tree:b=2,d=3"))
    whole.run("end")
    assert strip_events(load_run(out).events) == strip_events([to_jsonable(e.to_dict()) for e in whole.events])


def hrc_main_args(argv):
    """Run a subcommand without the CLI's error boundary (so the raised error itself can be checked)."""
    from hrc.cli import build_parser

    args = build_parser().parse_args(argv)
    return args.func(args)


def test_a_new_run_whose_first_checkpoint_fails_leaves_no_stubs(tmp_path, monkeypatch, capsys):
    import hrc.engine.checkpoint as ck_module

    monkeypatch.setattr(ck_module.np, "savez", lambda *a, **k: (_ for _ in ()).throw(OSError(errno.ENOSPC, "full")))
    out = tmp_path / "run"
    rc, err = cli(["run", *run_args("tree:b=2,d=2"), "--out", str(out)], capsys)
    assert rc == 2 and "full" in err and "there is no earlier checkpoint" in err
    assert sorted(p.name for p in out.iterdir()) == [".lock"]  # nothing that blocks a rerun


def test_a_save_killed_between_its_renames_is_recovered(run_copy, capsys):
    ck = run_copy / "checkpoint"
    engine = HRCEngine.load(run_copy)
    engine.step()
    engine.save(run_copy / "newer")                 # a complete save...
    ck.rename(run_copy / "checkpoint.old")          # ...killed after "checkpoint -> .old"
    (run_copy / "newer").rename(run_copy / "checkpoint.tmp")  # and before ".tmp -> checkpoint"
    resumed = HRCEngine.load(run_copy)
    assert len(resumed.events) == len(engine.events)  # the newer, complete save is the one read
    # an unfinished first save alone is named as such
    shutil.rmtree(run_copy / "checkpoint.old")
    (run_copy / "checkpoint.tmp" / "state.json").unlink()
    with pytest.raises(CheckpointError, match="unfinished save"):
        HRCEngine.load(run_copy)


# ----------------------------------------------------------------------------------------- signals
@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run, stepped in this process: events, summary, and after each step the probes
    and the replay buffers' sizes (what a checkpoint taken there must hold)."""
    engine = HRCEngine(config("tree:b=2,d=4"))
    after_step = [(0, [len(lv.buffer) for lv in engine.learner.levels])]
    while not engine.finished:
        engine.step()
        after_step.append((engine.total_probes, [len(lv.buffer) for lv in engine.learner.levels]))
    events = [to_jsonable(e.to_dict()) for e in engine.events]
    # the summary names its folder: the interrupted runs below write tmp_path / "run"
    return {"events": strip_events(events), "summary": to_jsonable(run_summary(engine, "run")),
            "after_step": after_step}


def _interrupted_then_resumed(tmp_path, capsys, sig, wait_lines: int, meanwhile=None) -> tuple[Path, int, str]:
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "hrc.cli", "run", *run_args("tree:b=2,d=4"), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    events = out / "events.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:  # the known point: after `wait_lines` events
        if events.is_file() and events.read_text().count("\n") >= wait_lines:
            break
        time.sleep(0.01)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    if meanwhile is not None:
        meanwhile(out, proc.pid)
        assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    return out, proc.returncode, err


def _assert_exact_resume(out: Path, reference, capsys) -> None:
    engine = HRCEngine.load(out)  # what the interrupted run left
    probes, sizes = reference["after_step"][len(engine.events)]
    # every transition the learner stored is counted in the probes: the checkpoint is the
    # uninterrupted run's state after exactly as many steps (never more transitions stored than counted)
    assert engine.total_probes == probes
    assert [len(lv.buffer) for lv in engine.learner.levels] == sizes
    rc, err = cli(["run", "--resume", str(out), "--quiet"], capsys)
    assert rc == 0, err
    run = load_run(out)
    assert strip_events(run.events) == reference["events"]
    drop = lambda s: {k: v for k, v in s.items() if k != "wall_seconds"}
    assert drop(run.summary) == drop(reference["summary"])
    assert list(run.curve["probes"]) == [e["probes"] for e in reference["events"] if e["kind"] == "Evaluated"]


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_resume_is_exact_after_sigint_and_sigterm(tmp_path, capsys, reference, sig):
    out, rc, err = _interrupted_then_resumed(tmp_path, capsys, sig, wait_lines=3)
    # the first signal lets the phase finish, saves the checkpoint there and says how to go on
    assert rc == 128 + sig, err
    assert "hrc run --resume" in err and "Traceback" not in err
    engine = HRCEngine.load(out)
    assert 3 <= len(engine.events) < len(reference["events"])
    assert load_run(out, allow_partial=True).events == [to_jsonable(e.to_dict()) for e in engine.events]
    _assert_exact_resume(out, reference, capsys)


@pytest.mark.slow
def test_resume_is_exact_after_sigkill(tmp_path, capsys, reference):
    def second_writer(out: Path, pid: int) -> None:
        # `hrc run --resume R` while the first run of R is still going: refused, nothing interleaved
        rc, err = cli(["run", "--resume", str(out), "--quiet"], capsys)
        assert rc == 2 and f"pid {pid}" in err, err

    out, rc, _ = _interrupted_then_resumed(tmp_path, capsys, signal.SIGKILL, wait_lines=6, meanwhile=second_writer)
    assert rc == -signal.SIGKILL
    _assert_exact_resume(out, reference, capsys)


# ----------------------------------------------------------------------------------------- cost workers
def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"  # a zombie has exited (in a container nobody may reap it)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc to find the pool's workers")
def test_cost_pool_workers_exit_when_the_sweep_is_killed():
    script = ("from hrc.cost import SweepConfig, run_sweep\n"
              "run_sweep(SweepConfig(family='tree', sizes=(8,), graphs=200, rules=('random',), "
              "error_models=('none',), workers=2))\n")
    parent = subprocess.Popen([sys.executable, "-c", script], env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        deadline = time.monotonic() + 60
        workers: list[int] = []
        while time.monotonic() < deadline and len(workers) < 2:
            assert parent.poll() is None
            workers = _children(parent.pid)
            time.sleep(0.1)
        assert len(workers) >= 2, "the pool did not start"
        parent.kill()  # SIGKILL: the pool gets no chance to stop its workers
        parent.wait()
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and any(_alive(w) for w in workers):
            time.sleep(0.2)
        left = [w for w in workers if _alive(w)]
        assert not left, f"workers {left} outlived the killed sweep"
    finally:
        for w in _children(parent.pid) + workers:
            if _alive(w):
                os.kill(w, signal.SIGKILL)
