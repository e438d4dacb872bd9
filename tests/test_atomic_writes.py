"""Every write is atomic and stays inside its folder.

One test per defect: a failing write (a full disk, a file-size limit, a read-only file system) leaves
the old file byte-identical with no temporary file behind; a symbolic link placed at a temporary or
output name is never followed; deleting the lock file during a live run admits no second writer; a
checkpoint copied in from another world's or configuration's run is refused; ``hrc sweep --out`` into a
run folder is refused. The hypothesis fuzz of the writers is in tests/test_atomic_fuzz.py.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import hrc.atomic as atomic
from hrc.cli import main as hrc_main
from hrc.engine.locks import FolderLock, FolderLockedError

ROOT = Path(__file__).resolve().parent.parent
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
TUNING = {"num_envs": 16, "samples_per_iteration": 16, "delta": 10, "attempts_per_iteration": 200,
          "train_chunk_attempts": 100, "eval_episodes": 16, "ranking.rollouts": 32, "goal_extra_attempts": 200}
POLICY = {"replay_capacity": 20000, "replay_capacity_high": 5000}


def run_args(env: str, seed: int = 1, budget: int = 30000) -> list[str]:
    args = ["--env", env, "--discovery", "oracle", "--rule", "hybrid", "--seed", str(seed), "--budget", str(budget),
            "--quiet"]
    for k, v in TUNING.items():
        args += ["--set", f"{k}={v}"]
    for k, v in POLICY.items():
        args += ["--set", f"policy.{k}={v}"]
    return args


def cli(argv, capsys) -> tuple[int, str]:
    rc = hrc_main(argv)
    return rc, capsys.readouterr().err


def snapshot(folder: Path) -> dict[str, object]:
    """Every entry of a folder but the lock file: a file's bytes, a link's target, a folder's name."""
    out: dict[str, object] = {}
    for p in sorted(folder.rglob("*")):
        if p.name == ".lock":
            continue
        key = str(p.relative_to(folder))
        out[key] = ("link", os.readlink(p)) if p.is_symlink() else p.read_bytes() if p.is_file() else "dir"
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """Three paused runs: "a" (tree b=2 d=3, seed 1), "world" (another world), "seed" (a's world, seed 2)."""
    base = tmp_path_factory.mktemp("runs")
    made = {}
    for name, env, seed, probes in (("a", "tree:b=2,d=3", 1, 700), ("world", "tree:b=2,d=2", 1, 300),
                                    ("seed", "tree:b=2,d=3", 2, 700)):
        out = base / name
        assert hrc_main(["run", *run_args(env, seed), "--max-probes", str(probes), "--out", str(out)]) == 0
        made[name] = out
    return made


@pytest.fixture
def run_a(runs, tmp_path) -> Path:
    dst = tmp_path / "run"
    shutil.copytree(runs["a"], dst, symlinks=True)
    return dst


def _leftovers(folder: Path, keep: set[str]) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name not in keep)


def _fd_in(fd: int, folder: Path) -> bool:
    try:
        return os.readlink(f"/proc/self/fd/{fd}").startswith(str(folder))
    except OSError:
        return False


# ------------------------------------------------------------------------ a failing write
@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="needs /proc to tell the write's file")
def test_a_full_disk_mid_write_leaves_the_old_file_byte_identical(tmp_path, monkeypatch):
    # The disk fills after part of the new content is on disk: the old summary must survive whole.
    target = tmp_path / "summary.json"
    target.write_bytes(b'{"old": true}\n')
    real_write = os.write

    def full_disk(fd, data):
        if _fd_in(fd, tmp_path):
            if len(data) > 8:
                return real_write(fd, bytes(data[:8]))   # a short write: the rest is retried ...
            raise OSError(errno.ENOSPC, "No space left on device")   # ... and the disk is full
        return real_write(fd, data)

    monkeypatch.setattr(os, "write", full_disk)
    with pytest.raises(OSError) as e:
        atomic.write_text_atomic(target, json.dumps({"new": "x" * 1000}))
    assert e.value.errno == errno.ENOSPC
    assert target.read_bytes() == b'{"old": true}\n'
    assert _leftovers(tmp_path, {"summary.json"}) == []


def test_a_failing_fsync_or_rename_leaves_the_old_file_and_no_temporary_file(tmp_path, monkeypatch):
    # fsync reports the lost write (EIO); a read-only file system refuses the rename (EROFS).
    target = tmp_path / "curve.csv"
    target.write_bytes(b"probes,training_probes,success\n1,1,0\n")
    for name, err in (("fsync", errno.EIO), ("replace", errno.EROFS)):
        def fail(*args, _err=err, **kw):
            raise OSError(_err, os.strerror(_err))
        with monkeypatch.context() as m:
            m.setattr(os, name, fail)
            with pytest.raises(OSError) as e:
                atomic.write_bytes_atomic(target, b"probes,training_probes,success\n")
        assert e.value.errno == err
        assert target.read_bytes() == b"probes,training_probes,success\n1,1,0\n"
        assert _leftovers(tmp_path, {"curve.csv"}) == []


EFBIG_SCRIPT = textwrap.dedent("""
    import json, resource, signal, sys
    from pathlib import Path
    import numpy as np
    import hrc.atomic as atomic
    from hrc.cli import main
    from hrc.discovery.data import TransitionData

    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # the write fails with EFBIG instead of killing us
    folder, limit = Path(sys.argv[1]), int(sys.argv[2])
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    errors = {}
    try:
        atomic.write_bytes_atomic(folder / "bytes.bin", b"n" * (4 * limit))
    except OSError as e:
        errors["bytes"] = e.errno
    try:
        with atomic.atomic_open(folder / "stream.txt", "w") as f:
            for _ in range(64):
                f.write("n" * limit)
    except OSError as e:
        errors["atomic_open"] = e.errno
    rng = np.random.default_rng(0)
    x = rng.integers(0, 2, (4000, 30), dtype=np.uint8)
    try:
        TransitionData(x, x, np.zeros(4000, dtype=np.int64), frozenset(), tuple(f"s{i}" for i in range(30))
                       ).save_npz(folder / "data.npz")
    except OSError as e:
        errors["npz"] = e.errno
    errors["graph_rc"] = main(["graph", "--env", "tree:b=3,d=4", "--out", str(folder / "graph.json")])
    print(json.dumps(errors))
""")


def test_a_file_size_limit_leaves_every_old_file_byte_identical(tmp_path):
    # `ulimit -f`: the kernel refuses the write past the limit (EFBIG). Before, `hrc graph --out` had
    # already truncated the existing file and left a partial graph in its place.
    limit = 4096
    olds = {"bytes.bin": b"old bytes\n", "stream.txt": b"old text\n", "data.npz": b"not even an npz\n",
            "graph.json": b'{"old": "graph"}\n'}
    for name, raw in olds.items():
        (tmp_path / name).write_bytes(raw)
    p = subprocess.run([sys.executable, "-c", EFBIG_SCRIPT, str(tmp_path), str(limit)], env=ENV,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    errors = json.loads(p.stdout.strip().splitlines()[-1])
    assert errors == {"bytes": errno.EFBIG, "atomic_open": errno.EFBIG, "npz": errno.EFBIG, "graph_rc": 2}
    assert "cannot write" in p.stderr and p.stderr.count("\n") == 1   # hrc graph: one line
    assert {n: (tmp_path / n).read_bytes() for n in olds} == olds
    assert _leftovers(tmp_path, set(olds)) == []
    # the same graph without the limit: bigger than the limit, so the test did exercise it
    assert hrc_main(["graph", "--env", "tree:b=3,d=4", "--out", str(tmp_path / "graph.json")]) == 0
    assert (tmp_path / "graph.json").stat().st_size > limit


# ------------------------------------------------------------------------ links at temporary names
def test_symlinked_temporary_names_are_not_followed_by_a_resume(run_a, tmp_path, capsys):
    # The attack: events.jsonl.tmp (and curve.csv.tmp, summary.json.tmp) linking outside must never make
    # `hrc run --resume` overwrite the outside file or turn events.jsonl into a link to it.
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "dir").mkdir()
    (outside / "dir" / "keep.txt").write_text("keep\n")
    for name in ("events.jsonl.tmp", "curve.csv.tmp", "summary.json.tmp", ".lock"):
        (outside / name).write_text(f"outside {name}\n")
        (run_a / name).unlink(missing_ok=True)
        os.symlink(outside / name, run_a / name)
    os.symlink(outside / "dir", run_a / "checkpoint.tmp")
    os.symlink(outside / "dir", run_a / "checkpoint.old")
    before = snapshot(outside)
    before_events = (run_a / "events.jsonl").read_text().splitlines()
    rc, err = cli(["run", "--resume", str(run_a), "--max-probes", "1200"], capsys)
    assert rc == 0, err
    assert snapshot(outside) == before                      # nothing outside the run folder changed
    for name in ("events.jsonl", "curve.csv", "summary.json", "checkpoint"):
        assert not (run_a / name).is_symlink()
    assert len((run_a / "events.jsonl").read_text().splitlines()) > len(before_events)   # the run did go on


def test_links_at_a_run_files_own_names_are_replaced_not_written_through(run_a, tmp_path, capsys):
    # A resume rewrites events.jsonl and curve.csv; a new run replaces empty stubs. Neither writes
    # through a link at those names to the file it names.
    outside = tmp_path / "outside.jsonl"
    outside.write_text('{"kind": "mine"}\n')
    (run_a / "events.jsonl").unlink()
    os.symlink(outside, run_a / "events.jsonl")
    rc, err = cli(["run", "--resume", str(run_a), "--max-probes", "800"], capsys)
    assert rc == 0, err
    assert outside.read_text() == '{"kind": "mine"}\n'
    assert not (run_a / "events.jsonl").is_symlink()
    # a new run over empty stubs that link outside (blank lines only: the folder holds no run)
    stub = tmp_path / "stub.txt"
    stub.write_text("\n\n")
    new = tmp_path / "new"
    new.mkdir()
    os.symlink(stub, new / "events.jsonl")
    os.symlink(stub, new / "curve.csv")
    rc, err = cli(["run", *run_args("tree:b=2,d=2"), "--max-probes", "100", "--out", str(new)], capsys)
    assert rc == 0, err
    assert stub.read_text() == "\n\n"
    assert not (new / "events.jsonl").is_symlink() and (new / "events.jsonl").stat().st_size > 0


def test_graph_out_never_follows_a_link_at_its_temporary_name(tmp_path):
    outside = tmp_path / "outside.txt"
    outside.write_text("precious\n")
    folder = tmp_path / "out"
    folder.mkdir()
    os.symlink(outside, folder / "g.json.tmp")
    assert hrc_main(["graph", "--env", "tree:b=2,d=2", "--out", str(folder / "g.json")]) == 0
    assert outside.read_text() == "precious\n"
    assert json.loads((folder / "g.json").read_text())["nodes"]


# ------------------------------------------------------------------------ the lock
def test_a_deleted_lock_file_admits_no_second_writer(run_a, capsys):
    # The lock is on the folder itself: deleting (or replacing) .lock while a writer holds it changes nothing.
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from hrc.engine.locks import FolderLock; "
                               "FolderLock(sys.argv[1]).acquire(); print('locked', flush=True); time.sleep(60)",
                               str(run_a)], stdout=subprocess.PIPE, text=True, env=ENV)
    try:
        assert holder.stdout.readline().strip() == "locked"
        (run_a / ".lock").unlink()
        with pytest.raises(FolderLockedError, match="being written by another process"):
            FolderLock(run_a).acquire()
        (run_a / ".lock").write_text("12345\n")   # a fresh file at the name: still the same folder
        before = snapshot(run_a)
        rc, err = cli(["run", "--resume", str(run_a), "--quiet"], capsys)
        assert rc == 2 and "being written by another process" in err and err.count("\n") == 1
        assert snapshot(run_a) == before
    finally:
        holder.kill()
        holder.wait()
    with FolderLock(run_a):   # the kernel dropped the lock with its process
        pass


# ------------------------------------------------------------------------ a foreign checkpoint
@pytest.mark.parametrize("source, why", [("world", "records the world"), ("seed", "other settings: seed")])
def test_a_checkpoint_from_another_run_is_refused(runs, run_a, source, why, capsys):
    # Before, a checkpoint/ copied in from another world's run resumed with exit 0 and replaced the
    # folder's own events and summary.
    shutil.rmtree(run_a / "checkpoint")
    shutil.copytree(runs[source] / "checkpoint", run_a / "checkpoint")
    before = snapshot(run_a)
    rc, err = cli(["run", "--resume", str(run_a), "--quiet"], capsys)
    assert rc == 2 and err.count("\n") == 1
    assert "belongs to another run" in err and why in err
    assert snapshot(run_a) == before


def test_a_foreign_checkpoint_is_refused_by_the_event_log_when_there_is_no_summary(runs, run_a, capsys):
    # A run killed before its first evaluation has no summary.json: its events.jsonl tells its run apart.
    (run_a / "summary.json").unlink()
    shutil.rmtree(run_a / "checkpoint")
    shutil.copytree(runs["seed"] / "checkpoint", run_a / "checkpoint")
    before = snapshot(run_a)
    rc, err = cli(["run", "--resume", str(run_a), "--quiet"], capsys)
    assert rc == 2 and err.count("\n") == 1 and "events.jsonl" in err
    assert snapshot(run_a) == before


def test_a_checkpoint_records_the_world_it_belongs_to(runs):
    state = json.loads((runs["world"] / "checkpoint" / "state.json").read_text())
    assert state["world"] == {"env": "tree:b=2,d=2", "env_options": state["config"]["env_options"],
                              "goal": json.loads((runs["world"] / "summary.json").read_text())["goal"]}


# ------------------------------------------------------------------------ sweep --out
def test_sweep_out_into_a_run_folder_is_refused(run_a, capsys):
    before = snapshot(run_a)
    rc, err = cli(["sweep", "--world", "tree:b=2,d=2", "--rules", "random", "--seeds", "0", "--discovery", "oracle",
                   "--budget", "1000", "--out", str(run_a), "--quiet"], capsys)
    assert rc == 2 and err.count("\n") == 1 and "is a run folder" in err
    assert snapshot(run_a) == before
