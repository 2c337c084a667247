"""The results store and ``--out`` under faults: a full disk, a read-only or non-folder
``--out``, a second process, kills at random points, a foreign or half-created store.

Each case asserts the exit code and message of the real CLI entry, that what was written
before is unchanged, and that the finished runs resume: every run stored exactly once, every
stored run with its files. Real file systems where the machine allows (a small or read-only
tmpfs, mounted as root), else a skip that says why.
"""

from __future__ import annotations

import contextlib
import json
import os
import random
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from aerohandling.cli import main
from aerohandling.evaluation.store import ResultStore, StoreError, out_dir_lock

TINY = {
    "name": "tiny",
    "reference": "baseline",
    "configurations": ["baseline", "combi_lamp_vg"],
    "drivers": {"ol": {"type": "open_loop"}},
    "seeds": 3,
    "min_pairs": 3,
    "env": {"lateral_aero": False},
    "scenarios": {"straight": {"scenario": "straight", "duration": 1.0}},
    "verdicts": {"straight_line_stability": {"metric": "yaw_rate_rms", "scenario": "straight"}},
    "metrics": ["yaw_rate_rms", "steering_torque_rms"],
}
N_RUNS = 6
RUN_KEYS = {(c, "ol", "straight", s) for c in TINY["configurations"] for s in range(3)}


def _campaign(tmp_path: Path, **over) -> str:
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump({**TINY, **over}))
    return str(path)


def _evaluate(campaign: str, out: Path, *extra: str) -> int:
    args = ["evaluate", "--campaign", campaign, "--out", str(out), "--backend", "inline"]
    return main([*args, "--no-progress", "--export", "", *extra])


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _stored_runs(out: Path) -> list[tuple]:
    with contextlib.closing(sqlite3.connect(out / "results.sqlite")) as conn:
        return conn.execute(
            "SELECT configuration, driver, scenario, seed FROM runs WHERE status='done'"
        ).fetchall()


def _n_stored(out: Path) -> int:
    """Runs stored so far, read while another process writes (-1: no store or no table yet)."""
    try:
        return len(_stored_runs(out)) if (out / "results.sqlite").exists() else -1
    except sqlite3.OperationalError:
        return -1


def _assert_complete(out: Path) -> None:
    """Every run stored exactly once, each with its trace and aero spectra."""
    rows = _stored_runs(out)
    assert len(rows) == N_RUNS and set(rows) == RUN_KEYS
    for cfg, drv, sc, seed in rows:
        assert (out / "traces" / f"{sc}__{cfg}__{drv}__seed{seed}.npz").is_file()
        assert (out / "aero_psd" / f"{sc}__{cfg}__{drv}__{seed}.npz").is_file()
    doc = json.loads((out / "summary.json").read_text())
    assert [v["verdict"] for v in doc["verdicts"]] == ["improved"]
    assert not (out / ".lock").exists()


@contextlib.contextmanager
def _tmpfs(path: Path, options: str):
    """A real tmpfs at ``path`` (root only), unmounted afterwards; skip where impossible."""
    path.mkdir(parents=True, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
                       capture_output=True, text=True)  # fmt: skip
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({options}): {r.stderr.strip()}")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=False)


def _fill(folder: Path) -> Path:
    """Fill the file system of ``folder`` up to the last byte; returns the filler file."""
    filler = folder / "filler.bin"
    with open(filler, "wb", buffering=0) as fh:
        for size in (1 << 20, 1 << 14, 1 << 10, 64, 1):
            with contextlib.suppress(OSError):
                while True:
                    fh.write(b"\0" * size)
    return filler


# -- --out that cannot be written ---------------------------------------------------------------
def test_out_is_a_file(tmp_path, capsys):
    out = tmp_path / "out.txt"
    out.write_text("a file, not a folder\n")
    assert _evaluate(_campaign(tmp_path), out) == 2
    err = capsys.readouterr().err
    assert "--out" in err and str(out) in err and "not a folder" in err
    assert out.read_text() == "a file, not a folder\n"
    assert _evaluate(_campaign(tmp_path), out / "sub") == 2
    assert "which is not a folder" in capsys.readouterr().err


def test_read_only_out_is_refused_and_left_as_it_was(tmp_path, capsys):
    campaign = _campaign(tmp_path)
    with _tmpfs(tmp_path / "ro", "size=4m") as ro:
        assert _evaluate(campaign, ro) == 0  # a finished campaign, then the disk turns ro
        r = subprocess.run(["mount", "-o", "remount,ro", str(ro)], capture_output=True)
        if r.returncode != 0:
            pytest.skip(f"cannot remount read-only: {r.stderr.decode().strip()}")
        before = _snapshot(ro)
        capsys.readouterr()
        assert _evaluate(campaign, ro) == 2
        err = capsys.readouterr().err
        assert "--out" in err and "Read-only file system" in err and "Traceback" not in err
        assert _evaluate(campaign, ro / "new") == 2  # a folder it would have to create
        assert "Read-only file system" in capsys.readouterr().err
        assert _snapshot(ro) == before


# -- a full disk ----------------------------------------------------------------------------------
def test_disk_full_while_running_then_resume(tmp_path, capsys, monkeypatch):
    import aerohandling.evaluation.runner as runner

    campaign = _campaign(tmp_path)
    real, calls, filler = runner.execute_batch, {"n": 0}, []

    def fill_after_two(data, jobs):  # 6 runs inline: 3 batches of 2 (runner.plan_batches)
        out = real(data, jobs)
        calls["n"] += 1
        if calls["n"] == 2:  # two runs stored; the disk fills before the third is written
            filler.append(_fill(disk))
        return out

    with _tmpfs(tmp_path / "disk", "size=2m") as disk:
        out = disk / "out"
        monkeypatch.setattr(runner, "execute_batch", fill_after_two)
        assert _evaluate(campaign, out) == 2
        err = capsys.readouterr().err
        assert "No space left on device" in err or "database or disk is full" in err
        assert "rerun the same command to resume" in err and "Traceback" not in err
        assert len(_stored_runs(out)) == 2  # the two finished runs are kept
        filler[0].unlink()  # space is freed
        monkeypatch.setattr(runner, "execute_batch", real)
        assert _evaluate(campaign, out) == 0
        assert "2 resumed from the store" in capsys.readouterr().out
        _assert_complete(out)


def test_disk_full_before_the_store_exists_then_resume(tmp_path, capsys):
    campaign = _campaign(tmp_path)
    with _tmpfs(tmp_path / "disk", "size=1m") as disk:
        out = disk / "out"
        out.mkdir()
        filler = _fill(disk)
        assert _evaluate(campaign, out) == 2
        err = capsys.readouterr().err
        assert "results.sqlite" in err or "No space left" in err
        assert "Traceback" not in err
        filler.unlink()
        assert _evaluate(campaign, out) == 0  # a store whose creation failed is fresh
        _assert_complete(out)


def test_store_with_no_tables_is_fresh_and_foreign_is_refused(tmp_path):
    path = tmp_path / "results.sqlite"
    with contextlib.closing(sqlite3.connect(path)) as conn:
        conn.execute("PRAGMA journal_mode=WAL")  # a file, a header, no table (creation failed)
    assert path.stat().st_size > 0
    with ResultStore(path) as st:
        assert st.runs() == []
    other = tmp_path / "other.sqlite"
    with contextlib.closing(sqlite3.connect(other)) as conn:
        conn.execute("CREATE TABLE runs (x)")
    before = other.read_bytes()
    with pytest.raises(StoreError, match=r"other.sqlite: not an aerohandling results store"):
        ResultStore(other)
    assert other.read_bytes() == before


def test_store_full_is_a_clear_error_and_keeps_committed_runs(tmp_path):
    """SQLite's own limit as a stand-in for a full disk (no mount needed)."""
    from aerohandling.evaluation.store import RunKey, RunResult

    path = tmp_path / "r.sqlite"
    with ResultStore(path) as st:
        st.write_run(RunResult(RunKey("c", "b", "d", "s", 0, "v"), {"m": (1.0, "1")}, False,
                               1, 0.1, {}))  # fmt: skip
        pages = st.conn.execute("PRAGMA page_count").fetchone()[0]
        st.conn.execute(f"PRAGMA max_page_count={pages}")
        big = {"blob": "x" * 200_000}
        with pytest.raises(StoreError, match=r"r.sqlite: cannot store the run .*full.*resume"):
            st.write_run(RunResult(RunKey("c", "b", "d", "s", 1, "v"), {}, False, 1, 0.1, big))
    with ResultStore(path) as st:
        assert [r["seed"] for r in st.runs()] == [0]


# -- one writer per --out -------------------------------------------------------------------------
_HOLDER = """
import sys, time
from aerohandling.evaluation.store import out_dir_lock
with out_dir_lock(sys.argv[1]):
    print("held", flush=True)
    time.sleep(120)
"""


def test_second_process_is_refused_with_the_holder_pid(tmp_path, capsys):
    out = tmp_path / "out"
    holder = subprocess.Popen([sys.executable, "-c", _HOLDER, str(out)], stdout=subprocess.PIPE,
                              text=True)  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        before = _snapshot(out)
        assert _evaluate(_campaign(tmp_path), out) == 2
        err = capsys.readouterr().err
        assert f"pid {holder.pid}" in err and "in use by another aerohandling process" in err
        assert _snapshot(out) == before and not (out / "results.sqlite").exists()
    finally:
        holder.kill()  # SIGKILL: no cleanup, the lock file stays behind
        holder.wait()
    assert (out / ".lock").exists()
    with out_dir_lock(out):  # a dead holder never blocks
        with pytest.raises(StoreError, match=f"pid {os.getpid()}"):
            with out_dir_lock(out):  # and a second holder in one process is refused too
                pass
    assert not (out / ".lock").exists()


def test_wait_for_the_lock(tmp_path):
    import threading

    out = tmp_path / "out"
    holder = subprocess.Popen([sys.executable, "-c", _HOLDER, str(out)], stdout=subprocess.PIPE,
                              text=True)  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        threading.Timer(0.3, holder.kill).start()  # the holder ends while we wait
        with out_dir_lock(out, wait=True) as lock:
            assert holder.wait() != 0  # acquired only once the holder was gone
            assert lock.read_text().startswith(f"pid {os.getpid()} on host ")
    finally:
        holder.kill()
        holder.wait()

    # the CLI: evaluate --wait runs once the holder is gone
    holder = subprocess.Popen([sys.executable, "-c", _HOLDER, str(out)], stdout=subprocess.PIPE,
                              text=True)  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        threading.Timer(0.3, holder.kill).start()
        assert _evaluate(_campaign(tmp_path), out, "--wait") == 0
        assert holder.wait() != 0 and len(_stored_runs(out)) > 0
    finally:
        holder.kill()
        holder.wait()


# -- kills -------------------------------------------------------------------------------------
def test_kill_right_after_a_commit_loses_no_file(tmp_path, monkeypatch):
    from aerohandling.evaluation.evaluate import evaluate
    from aerohandling.evaluation.store import ResultStore as Store

    real, calls = Store.write_run, {"n": 0}

    def commit_then_die(self, result):
        run_id = real(self, result)
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt  # as if killed just after the second commit
        return run_id

    monkeypatch.setattr(Store, "write_run", commit_then_die)
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        evaluate(_campaign(tmp_path), out, backend="inline", progress=False, exports=())
    rows = _stored_runs(out)
    assert len(rows) == 2
    for cfg, drv, sc, seed in rows:  # both stored runs have their files
        assert (out / "traces" / f"{sc}__{cfg}__{drv}__seed{seed}.npz").is_file()
    assert not (out / ".lock").exists()


def test_missing_files_of_stored_runs_are_regenerated(tmp_path, capsys):
    campaign = _campaign(tmp_path)
    out = tmp_path / "out"
    assert _evaluate(campaign, out) == 0
    trace = out / "traces" / "straight__combi_lamp_vg__ol__seed1.npz"
    psd = out / "aero_psd" / "straight__baseline__ol__2.npz"
    with np.load(trace) as z:
        before = {k: z[k] for k in z.files}
    db = (out / "results.sqlite").read_bytes()
    trace.unlink()
    psd.unlink()
    capsys.readouterr()
    assert _evaluate(campaign, out) == 0
    doc = json.loads((out / "summary.json").read_text())
    assert doc["run_counts"] == {"total": 6, "skipped": 6, "ran": 0, "terminated": 0,
                                 "regenerated": 2}  # fmt: skip
    with np.load(trace) as z:
        assert all(np.array_equal(z[k], before[k]) for k in before)
    assert psd.is_file()
    assert (out / "results.sqlite").read_bytes() == db  # the store is not written again
    _assert_complete(out)


def _kill_and_resume(tmp_path: Path, kills: int, seed: int) -> None:
    """SIGKILL a CLI ``evaluate`` at ``kills`` random times, then resume to the end."""
    campaign = _campaign(tmp_path)
    out = tmp_path / "out"
    cli = "import sys; from aerohandling.cli import main; sys.exit(main())"
    cmd = [sys.executable, "-c", cli, "evaluate", "--campaign", campaign,
           "--out", str(out), "--backend", "inline", "--no-progress", "--export", ""]  # fmt: skip
    rng = random.Random(seed)
    for _ in range(kills):
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        # a random point: once `target` runs are stored (0: during the first run; N_RUNS:
        # while the report is written), plus a random fraction of a run
        target, t0 = rng.randint(0, N_RUNS), time.monotonic()
        while p.poll() is None and time.monotonic() - t0 < 120:
            if _n_stored(out) >= target:
                break
            time.sleep(0.02)
        time.sleep(rng.uniform(0.0, 0.3))
        p.send_signal(signal.SIGKILL)
        p.wait()
        if (out / "results.sqlite").exists():
            rows = _stored_runs(out)
            assert len(rows) == len(set(rows)) <= N_RUNS  # never duplicated
            for cfg, drv, sc, s in rows:  # never a stored run without its files
                assert (out / "traces" / f"{sc}__{cfg}__{drv}__seed{s}.npz").is_file()
                assert (out / "aero_psd" / f"{sc}__{cfg}__{drv}__{s}.npz").is_file()
    print("\nstored after the kills:", len(_stored_runs(out)) if (out / "results.sqlite").exists()
          else "no store")  # fmt: skip
    assert _evaluate(campaign, out) == 0  # the resume, in this process
    _assert_complete(out)


@pytest.mark.slow  # the fast suite keeps test_kill_right_after_a_commit_loses_no_file
def test_kill_at_a_random_point_then_resume(tmp_path):
    _kill_and_resume(tmp_path, kills=1, seed=1)


@pytest.mark.slow
def test_kill_at_several_random_points_then_resume(tmp_path):
    _kill_and_resume(tmp_path, kills=4, seed=2)


def _sigint_disposition() -> str:
    return "ignored" if signal.getsignal(signal.SIGINT) == signal.SIG_IGN else "handled"


def test_pool_workers_ignore_ctrl_c():
    """Ctrl-C reaches the whole process group: the pool's workers must ignore it (the parent
    alone stops and says so once), from their first import on; the parent's handler is back
    afterwards."""
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    from aerohandling.evaluation.runner import _sigint_ignored

    before = signal.getsignal(signal.SIGINT)
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as ex:
        with _sigint_ignored():
            fut = ex.submit(_sigint_disposition)
        assert fut.result(timeout=60) == "ignored"
    assert signal.getsignal(signal.SIGINT) is before


def test_drive_is_refused_while_another_process_writes_the_folder(tmp_path, capsys):
    """`drive` takes the same one-writer lock as `evaluate`: a second writer (here a lock held
    through another open file, which flock treats as another process) is refused, and the
    folder keeps only what it had."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "sentinel.txt").write_text("keep")
    with out_dir_lock(out):
        before = {p.name: p.read_bytes() for p in out.iterdir()}
        assert main(["drive", "--script", "demo", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "in use by another aerohandling process" in err and f"pid {os.getpid()}" in err
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_a_second_campaign_in_the_same_out_is_refused(tmp_path, capsys):
    """Campaigns 'tiny' and 'other' write the same summary.json, report.html and trace names:
    the second must be refused before it replaces anything, and 'tiny' still resumes."""
    out = tmp_path / "out"
    one = _campaign(tmp_path, seeds=1)
    assert _evaluate(one, out) == 0
    before = _snapshot(out)
    other = tmp_path / "other.yaml"
    other.write_text(yaml.safe_dump({**TINY, "seeds": 1, "name": "other"}))
    capsys.readouterr()
    assert _evaluate(str(other), out) == 2
    err = capsys.readouterr().err
    assert "holds campaign 'tiny' (2 finished runs)" in err and "choose another --out" in err
    assert "Traceback" not in err
    assert _snapshot(out) == before
    assert _evaluate(one, out) == 0  # the same campaign resumes


@pytest.mark.slow  # a missing file's regeneration stays in the fast suite
def test_a_truncated_or_overwritten_run_file_is_regenerated(tmp_path, capsys):
    """A trace cut short (a copy that failed) or a spectra file overwritten by junk is
    repeated on resume like a missing one, not a BadZipFile traceback in the report; a file
    corrupted inside (a flipped byte) is refused naming it and the fix."""
    out = tmp_path / "out"
    campaign = _campaign(tmp_path)
    assert _evaluate(campaign, out) == 0
    trace = out / "traces" / "straight__baseline__ol__seed0.npz"
    good = trace.read_bytes()
    trace.write_bytes(good[:100])
    (out / "aero_psd" / "straight__baseline__ol__1.npz").write_bytes(b"junk\n")
    capsys.readouterr()
    assert _evaluate(campaign, out) == 0
    doc = json.loads((out / "summary.json").read_text())
    assert doc["run_counts"]["regenerated"] == 2 and doc["run_counts"]["ran"] == 0
    assert trace.read_bytes() == good  # bit-identical
    _assert_complete(out)
    flipped = bytearray(good)
    flipped[len(flipped) // 3] ^= 0xFF
    trace.write_bytes(bytes(flipped))
    assert _evaluate(campaign, out) == 2
    err = capsys.readouterr().err
    assert str(trace) in err and "unreadable run file" in err and "delete it" in err
    assert "Traceback" not in err
