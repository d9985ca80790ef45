"""routec bench / crosscheck on real Dask clusters: a LocalCluster, and `dask scheduler` + `dask worker`
processes on 127.0.0.1 with one worker killed mid-run — then no row is lost or doubled.

Every cluster here runs in subprocesses (the command as a user runs it), so the no-network fixture
of the test process does not apply to them; they listen and connect on 127.0.0.1 only.
"""

import csv
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
ROUTEC = [sys.executable, "-m", "routec"]
# `dask scheduler` / `dask worker`, run by this interpreter (a venv's bin/ need not be on PATH).
DASK_SCHEDULER = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
DASK_WORKER = [sys.executable, "-m", "distributed.cli.dask_worker"]


def _rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    text = path.read_text()
    return list(csv.DictReader(io.StringIO(text[: text.rfind("\n") + 1])))


def _routec(*args, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([*ROUTEC, *args], capture_output=True, text=True, timeout=timeout)


def test_a_local_cluster_gives_the_rows_of_one_worker(tmp_path):
    """Tests that --workers 2 (a LocalCluster) gives the same rows and table as one worker in-process."""
    files = [str(EXAMPLES / f) for f in ("square.route", "bracket.route", "costs_only.route")]
    tables = {}
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}.csv"
        run = _routec("bench", *files, "--backends", "exact,mip:highs", "--runs", "3", "--time-limit", "10",
                      "--workers", workers, "--csv", str(out))
        assert run.returncode == 0, run.stderr
        assert "Traceback" not in run.stderr
        tables[workers] = run.stdout
        rows = sorted(_rows(out), key=lambda r: r["key"])
        assert len(rows) == 3 * 2 * 3 + 3 and len({r["key"] for r in rows}) == len(rows)
        tables[workers + "rows"] = [(r["key"], r["status"], round(float(r["cost"]), 9)) for r in rows]
    assert tables["1rows"] == tables["2rows"]
    strip = [line for line in tables["1"].splitlines() if "time s" not in line and "|---" not in line]
    assert [line.split("|")[:7] for line in strip if line.startswith("| ")] == \
           [line.split("|")[:7] for line in tables["2"].splitlines() if line.startswith("| ") and "time s" not in line]


def test_crosscheck_on_a_local_cluster_matches_one_worker(tmp_path):
    """Tests that crosscheck of several files on --workers 2 gives the verdicts of one worker."""
    files = [str(EXAMPLES / f) for f in ("square.route", "bracket.route", "impossible.route", "one_way.route")]
    listings = []
    for workers in ("1", "2"):
        run = _routec("crosscheck", *files, "--backends", "exact,mip:highs", "--workers", workers)
        assert run.returncode == 0, run.stderr
        listings.append([(x["file"], x["verdict"], x["optimum"]) for x in json.loads(run.stdout)])
    assert listings[0] == listings[1] and {v for _, v, _ in listings[0]} == {"agree"}


@pytest.fixture
def dask_cluster(tmp_path):
    """`dask scheduler` and two `dask worker` processes (no nanny: a killed worker stays dead)."""
    info = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "3"}
    procs = [subprocess.Popen([*DASK_SCHEDULER, "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(info)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              env=env)]
    deadline = time.monotonic() + 60
    while not info.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    address = json.loads(info.read_text())["address"]
    for k in range(2):
        procs.append(subprocess.Popen([*DASK_WORKER, address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                                       "--host", "127.0.0.1", "--name", f"w{k}"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env))
    yield address, procs[1:]
    for p in procs:  # test processes holding no state worth a graceful stop
        p.kill()
        p.wait(timeout=20)


def test_a_worker_killed_mid_run_loses_and_doubles_no_row(tmp_path, dask_cluster):
    """Tests that killing one of two `dask worker`s mid-bench reruns its task on the other: every row once."""
    address, workers = dask_cluster
    out, optima = tmp_path / "runs.csv", tmp_path / "optima.csv"
    optima.write_text("door106,1.0\n")
    runs = 10
    proc = subprocess.Popen([*ROUTEC, "bench", str(EXAMPLES / "paper" / "door106.route"), "--backends", "ortools",
                             "--runs", str(runs), "--time-limit", "1", "--optima", str(optima), "--scheduler",
                             address, "--csv", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while len(_rows(out)) < 2 and time.monotonic() < deadline:
        time.sleep(0.1)
    assert len(_rows(out)) >= 2, "no rows arrived"
    victim = workers[0]
    victim.send_signal(signal.SIGKILL)  # mid-task: each task runs for its whole 1 s limit
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    rows = _rows(out)
    keys = [r["key"] for r in rows]
    assert sorted(keys) == sorted(f"run|{EXAMPLES / 'paper' / 'door106.route'}|ortools|{k}|1"
                                  for k in range(1, runs + 1))
    assert all(r["status"] in ("feasible", "optimal", "unknown") for r in rows), [(r["status"], r["note"]) for r in rows]
    survivor_pid = str(workers[1].pid)
    assert any(r["worker"].endswith(":" + survivor_pid) for r in rows[-3:])
    assert "| door106 |" in stdout


def _default_ctrl_c() -> None:
    """In the child: SIGINT back to its default and unblocked, as a shell starts a command.

    An ignored or blocked signal is inherited across exec; earlier tests in this pytest process
    (solver libraries, the in-process cluster) may have left SIGINT so, and the bench would then
    never see the Ctrl-C this test sends.
    """
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _ignored_ctrl_c() -> None:
    """In the child: SIGINT unblocked but ignored, as a non-interactive shell starts a background job."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.parametrize("started_with", [_default_ctrl_c, _ignored_ctrl_c], ids=["default", "ignored"])
def test_ctrl_c_on_a_local_cluster_keeps_the_finished_rows(tmp_path, started_with):
    """Tests that Ctrl-C of a --workers 2 bench cancels the rest, exits 130, and keeps whole rows that
    --resume completes — also when the bench started with SIGINT ignored, as the in-process batch does."""
    out, optima = tmp_path / "runs.csv", tmp_path / "optima.csv"
    optima.write_text("door106,1.0\n")
    # 12 runs of 1.5 s on 2 workers: about 9 s of work, so the Ctrl-C after 2 rows always lands mid-run
    args = ["bench", str(EXAMPLES / "paper" / "door106.route"), "--backends", "ortools", "--runs", "12",
            "--time-limit", "1.5", "--optima", str(optima), "--workers", "2", "--csv", str(out)]
    # Its own process group, Ctrl-C'd as a terminal does: every process of the group (workers too) gets SIGINT.
    proc = subprocess.Popen([*ROUTEC, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=started_with)
    deadline = time.monotonic() + 120
    while len(_rows(out)) < 2 and time.monotonic() < deadline:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)
    t0 = time.monotonic()
    _, stderr = proc.communicate(timeout=120)
    assert time.monotonic() - t0 < 15, "Ctrl-C took too long to stop the bench"
    assert proc.returncode == 130 and "interrupted" in stderr and "Traceback" not in stderr
    kept = _rows(out)
    assert 2 <= len(kept) < 12 and out.read_text().endswith("\n")
    here = [a if a != "2" else "1" for a in args]  # resume in-process: the CSV does not care where rows came from
    run = _routec(*here, "--resume")
    assert run.returncode == 0, run.stderr
    rows = _rows(out)
    assert len(rows) == 12 and len({r["key"] for r in rows}) == 12 and rows[: len(kept)] == kept
