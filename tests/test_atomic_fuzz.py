"""Fuzz of the package's writers: random old and new contents × a failure at a random
point (a full disk after k bytes, the kernel's file-size limit at k bytes, a failing fsync, a read-only file system at the
rename or at the temporary file's creation, the writer's own code raising mid-stream), each with a
symbolic link to a file outside the folder planted at the predictable temporary name (NAME.tmp). After every case the
target holds its old bytes (the write failed) or its complete new bytes (it succeeded), never part of
either; no temporary file is left; the file outside is unchanged.

Derandomized: the same cases on every run. The per-category counts are checked at the end, so a change
to the strategies that starves a category fails here rather than passing with fewer cases.
"""

from __future__ import annotations

import contextlib
import errno
import os
import resource
import tempfile
from collections import Counter
from pathlib import Path
from unittest import mock

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hrc.atomic as atomic
from hrc.engine.runs import RunWriter, dumps
from hrc.graphs.io import write_output

pytestmark = pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="needs /proc to tell a write's file")

WRITERS = ("bytes", "text", "stream", "run_summary", "graph_out")
FAILURES = ("none", "write", "fsize", "fsync", "replace", "mkstemp", "inside")
COUNTS: Counter = Counter()
OUTCOMES: Counter = Counter()
CASES = 560


def _fd_in(fd: int, folder: str) -> bool:
    try:
        return os.readlink(f"/proc/self/fd/{fd}").startswith(folder)
    except OSError:
        return False


@contextlib.contextmanager
def failing(failure: str, folder: str, after: int, err: int):
    """Make one system call fail for files inside ``folder`` only (everything else writes normally)."""
    real_write, written = os.write, [0]

    def write(fd, data):
        if not _fd_in(fd, folder):
            return real_write(fd, data)
        room = after - written[0]
        if room <= 0:
            raise OSError(err, os.strerror(err))
        n = real_write(fd, bytes(memoryview(data)[:room]))   # a short write up to the limit, as the kernel does
        written[0] += n
        return n

    def fail(*a, **k):
        raise OSError(err, os.strerror(err))

    patches = {"write": mock.patch.object(os, "write", write), "fsync": mock.patch.object(os, "fsync", fail),
               "replace": mock.patch.object(os, "replace", fail),
               "mkstemp": mock.patch.object(tempfile, "mkstemp", fail)}
    if failure == "fsize":   # the kernel's own file-size limit (ulimit -f): catches a write of any kind
        soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
        resource.setrlimit(resource.RLIMIT_FSIZE, (after, hard))
        try:
            yield   # Python ignores SIGXFSZ: a write past the limit fails with EFBIG
        finally:
            resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        return
    with patches.get(failure, contextlib.nullcontext()):
        yield


def expected_bytes(writer: str, new: bytes) -> bytes:
    """What a complete write by ``writer`` of ``new`` leaves in its file."""
    if writer == "text":
        return new.decode("latin-1").encode("utf-8")
    if writer == "run_summary":
        return (dumps({"data": new.decode("latin-1")}) + "\n").encode("utf-8")
    return new


def _write(writer: str, target: Path, new: bytes, failure: str, after: int, err: int,
           run_writer: RunWriter | None) -> None:
    """Run one writer over ``target``."""
    if writer == "bytes":
        atomic.write_bytes_atomic(target, new)
        return
    if writer == "text":
        # every byte a character: non-ASCII ones take two bytes in UTF-8
        atomic.write_text_atomic(target, new.decode("latin-1"))
        return
    if writer == "stream":
        # np.savez / torch.save / DataFrame.to_csv write through a file object in pieces
        with atomic.atomic_open(target, "wb") as f:
            for k in range(0, len(new), 7):
                if failure == "inside" and k >= after:
                    raise OSError(err, "the writer's library failed mid-stream")
                f.write(new[k:k + 7])
        return
    if writer == "run_summary":
        run_writer.write_summary({"data": new.decode("latin-1")})
        return
    if writer == "graph_out":
        write_output(target, new)
        return
    raise AssertionError(writer)


TARGET_NAMES = {"bytes": "data.bin", "text": "notes.txt", "stream": "arrays.npz", "run_summary": "summary.json",
                "graph_out": "graph.json"}
RUN_FILES = {"events.jsonl", "curve.csv", ".lock"}   # what a RunWriter makes in its folder besides the summary


@settings(derandomize=True, max_examples=CASES, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(writer=st.sampled_from(WRITERS), failure=st.sampled_from(FAILURES),
       old=st.one_of(st.none(), st.binary(max_size=300)), new=st.binary(max_size=3000),
       cut=st.integers(0, 120), err=st.sampled_from([errno.ENOSPC, errno.EFBIG, errno.EIO, errno.EROFS]))
def fuzz_writers(writer, failure, old, new, cut, err):
    if failure == "inside" and writer != "stream":
        failure = "write"   # only a streaming writer runs its caller's code between two writes
    expected = expected_bytes(writer, new)
    after = len(expected) * cut // 100   # the failure point: mostly inside the new content, sometimes past it
    with tempfile.TemporaryDirectory(prefix="hrc-fuzz-") as top:
        folder = Path(top) / "out"
        folder.mkdir()
        outside = Path(top) / "outside.txt"
        outside.write_bytes(b"outside the folder\n")
        target = folder / TARGET_NAMES[writer]
        os.symlink(outside, folder / (target.name + ".tmp"))   # the predictable name a naive writer would open
        if old is not None:
            target.write_bytes(old)
        # a run's writer is open before the write, as during a run (its lock and files are not under test here)
        run_writer = RunWriter(folder, resume=True) if writer == "run_summary" else None
        before = set(os.listdir(folder))
        try:
            with failing(failure, str(folder), after, err):
                _write(writer, target, new, failure, after, err, run_writer)
        except OSError as e:
            raised = e
        else:
            raised = None
        finally:
            if run_writer is not None:
                run_writer.close()
        if failure == "none" or (failure in ("write", "fsize", "inside") and after >= len(expected)):
            assert raised is None, f"{writer}: nothing failed, yet {raised!r}"   # the room sufficed
        if raised is None:
            assert target.read_bytes() == expected, f"{writer}: the new file is not complete"
            OUTCOMES["new file complete"] += 1
        else:
            assert (target.read_bytes() if old is not None else None) == old, f"{writer}: the old file changed"
            OUTCOMES["old file intact"] += 1
        left = set(os.listdir(folder)) - before - {target.name} - (RUN_FILES if writer == "run_summary" else set())
        assert not left, f"{writer} after {failure}: left {sorted(left)} behind"
        assert outside.read_bytes() == b"outside the folder\n"
        assert (folder / (target.name + ".tmp")).is_symlink()   # not followed, not even replaced
        COUNTS[writer, failure] += 1


def test_fuzz_every_writer_keeps_the_old_file_or_writes_the_new_one_whole():
    COUNTS.clear()
    OUTCOMES.clear()
    fuzz_writers()
    assert sum(COUNTS.values()) >= 500
    by_writer = Counter({w: sum(n for (w2, _), n in COUNTS.items() if w2 == w) for w in WRITERS})
    by_failure = Counter({f: sum(n for (_, f2), n in COUNTS.items() if f2 == f) for f in FAILURES})
    print(f"\nfuzz cases by writer {dict(by_writer)}; by failure {dict(by_failure)}; outcomes {dict(OUTCOMES)}")
    assert min(by_writer.values()) >= 60 and by_failure["inside"] >= 5   # "inside": the streaming writer only
    assert min(n for f, n in by_failure.items() if f != "inside") >= 30
    assert OUTCOMES["old file intact"] >= 200 and OUTCOMES["new file complete"] >= 100
