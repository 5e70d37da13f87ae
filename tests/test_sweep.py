"""Tests of the generic sweep engine (biped_drake.sweep) on real Dask clusters: a LocalCluster,
and a `dask scheduler` + `dask worker` started as subprocesses on 127.0.0.1 (killed by the
fixture's finalizer). The run functions live in biped_drake.sweep.testing so that worker
processes can import them. No test uses randomness except seeded numpy in random_walk."""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import psutil
import pytest
from distributed import Client

from biped_drake.sweep import add_sweep_arguments, run_id, run_sweep
from biped_drake.sweep.cluster import open_client
from biped_drake.sweep.progress import Progress
from biped_drake.sweep.testing import die_if, fail_if, random_walk, shift, slow, square

FIXED = ["id", "outcome", "reason", "wall_time", "worker"]


def read_csv(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    """Return the header and rows of a CSV file."""
    with path.open(newline="") as stream:
        reader = csv.DictReader(stream)
        return list(reader.fieldnames or []), list(reader)


def calls(marks: Path) -> int:
    """Return the number of run-function calls that left a mark file in ``marks``."""
    return len(list(marks.iterdir()))


def _cmdline(proc: psutil.Process) -> list[str]:
    """Return the command line of a process ([] once it is gone)."""
    try:
        return proc.cmdline()
    except psutil.Error:
        return []


class ExternalCluster:
    """A `dask scheduler` and `dask worker` subprocesses on 127.0.0.1 (own process groups)."""

    def __init__(self, tmp: Path):
        self.tmp = tmp
        self.file = tmp / "scheduler.json"
        self.procs: list[subprocess.Popen] = []

    def _spawn(self, module: str, *args: str, log: str) -> subprocess.Popen:
        """Start ``python -m module args`` in its own session, output to a log file."""
        with (self.tmp / log).open("w") as out:
            proc = subprocess.Popen(
                [sys.executable, "-m", module, *args],
                stdout=out,
                stderr=subprocess.STDOUT,
                start_new_session=True,
                cwd=self.tmp,
            )
        self.procs.append(proc)
        return proc

    def start_scheduler(self) -> str:
        """Start the scheduler (idle timeout 120 s) and return its address."""
        self._spawn(
            "distributed.cli.dask_scheduler",
            *("--host", "127.0.0.1", "--port", "0", "--scheduler-file", str(self.file)),
            *("--no-dashboard", "--dashboard-address", "127.0.0.1:0", "--idle-timeout", "120s"),
            log="scheduler.log",
        )
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            if self.file.is_file():
                try:
                    return json.loads(self.file.read_text())["address"]
                except (ValueError, KeyError):
                    pass
            time.sleep(0.05)
        raise RuntimeError(f"scheduler did not start: {(self.tmp / 'scheduler.log').read_text()}")

    def start_worker(self, name: str, nanny: bool = True) -> subprocess.Popen:
        """Start one single-threaded worker (with or without a nanny) on the scheduler."""
        return self._spawn(
            "distributed.cli.dask_worker",
            *("--scheduler-file", str(self.file), "--nthreads", "1", "--nworkers", "1"),
            *("--host", "127.0.0.1", "--no-dashboard", "--death-timeout", "30", "--name", name),
            "--nanny" if nanny else "--no-nanny",
            log=f"{name}.log",
        )

    def workers(self, address: str, n: int) -> dict[str, int]:
        """Wait for ``n`` workers; return worker address -> pid."""
        with Client(address, timeout=30, set_as_default=False) as client:
            client.wait_for_workers(n, timeout=30)
            return client.run(os.getpid)

    def kill(self) -> None:
        """SIGKILL every process group started, then reap them."""
        for proc in self.procs:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        for proc in self.procs:
            proc.wait(timeout=10)


@pytest.fixture
def external(tmp_path, request):
    """An ExternalCluster in tmp_path whose processes are killed when the test ends."""
    cluster = ExternalCluster(tmp_path)
    request.addfinalizer(cluster.kill)
    return cluster


def test_local_cluster_rows_csv_and_json(tmp_path):
    """A 2-worker LocalCluster sweep gives one correct row per run, in the CSV's fixed column
    order, a complete sweep.json, and rows from 2 distinct workers (8 tasks of 0.2 s)."""
    runs = [{"x": x, "sleep": 0.2} for x in range(8)]
    result = run_sweep(runs, square, tmp_path, workers=2, progress=False)
    assert not result.interrupted and result.exit_code == 0
    assert (result.done, result.skipped, result.workers) == (8, 0, 2)
    assert result.counts == {"completed": 8}
    assert [row["id"] for row in result.rows] == [run_id(p) for p in runs]
    for row, params in zip(result.rows, runs, strict=True):
        assert row["x"] == params["x"] and row["y"] == params["x"] ** 2  # exact integers
        assert row["outcome"] == "completed" and row["reason"] is None
        assert 0.2 <= row["wall_time"] < 5.0  # [s] slept 0.2 s inside the task
        assert row["worker"].startswith("tcp://127.0.0.1:")
    assert len({row["worker"] for row in result.rows}) == 2
    header, rows = read_csv(tmp_path / "results.csv")
    assert header == ["id", "x", "sleep", "outcome", "reason", "y", "wall_time", "worker"]
    assert sorted(r["id"] for r in rows) == sorted(run_id(p) for p in runs)
    by_id = {r["id"]: r for r in rows}
    for row in result.rows:
        assert int(by_id[row["id"]]["y"]) == row["y"]
        assert float(by_id[row["id"]]["wall_time"]) == row["wall_time"]  # repr round trip
    meta = json.loads((tmp_path / "sweep.json").read_text())
    assert meta["interrupted"] is False and meta["cluster"] == "LocalCluster"
    assert meta["scheduler"].startswith("tcp://127.0.0.1:") and meta["workers"] == 2
    assert meta["totals"]["runs"] == 8 and meta["totals"]["done"] == 8
    assert meta["totals"]["skipped"] == 0 and meta["totals"]["outcomes"] == {"completed": 8}
    assert {"python", "dask", "distributed", "numpy"} <= set(meta["versions"])
    assert [r["params"] for r in meta["runs"]] == runs
    assert meta["fn"] == "biped_drake.sweep.testing.square"


def test_local_cluster_listens_on_loopback_and_closes():
    """The local cluster's scheduler, workers and nannies listen only on 127.0.0.1 (never the
    fixed dashboard port 8787), its workers ignore SIGINT, and its worker processes are gone
    after the context exits."""
    me = psutil.Process()
    with open_client(workers=2) as (client, info):
        assert info.kind == "LocalCluster" and info.address.startswith("tcp://127.0.0.1:")
        workers = [psutil.Process(pid) for pid in client.run(os.getpid).values()]
        assert len(workers) == 2 and all(me.pid != w.pid for w in workers)
        listening = [
            c.laddr
            for p in [me, *workers]
            for c in p.net_connections(kind="inet")
            if c.status == psutil.CONN_LISTEN
        ]
        assert listening and all(a.ip == "127.0.0.1" for a in listening), listening
        assert all(a.port != 8787 for a in listening)
        handlers = client.run(signal.getsignal, signal.SIGINT)
        assert set(handlers.values()) == {signal.SIG_IGN}  # Ctrl-C is for the sweep process
    _, alive = psutil.wait_procs(workers, timeout=10)
    assert not alive


def test_external_scheduler_and_worker(external, tmp_path):
    """A sweep through scheduler=ADDRESS runs on the external worker, names its address in
    every row, and leaves the external scheduler running."""
    address = external.start_scheduler()
    external.start_worker("w0")
    (worker,) = external.workers(address, 1)
    runs = [{"x": x} for x in range(4)]
    result = run_sweep(runs, square, tmp_path / "out", scheduler=address, progress=False)
    assert result.counts == {"completed": 4} and result.scheduler == address
    assert {row["worker"] for row in result.rows} == {worker}
    meta = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert meta["cluster"] == "external" and meta["scheduler"] == address
    assert set(external.workers(address, 1)) == {worker}  # the scheduler is still up


def test_worker_killed_mid_sweep(external, tmp_path):
    """SIGKILL of a worker while it runs a task: Dask reruns its tasks on the other worker and
    the sweep ends with every row present and completed."""
    address = external.start_scheduler()
    victim = external.start_worker("victim", nanny=False)
    external.start_worker("survivor", nanny=False)
    pids = external.workers(address, 2)
    survivor_pid = next(pid for pid in pids.values() if pid != victim.pid)
    marks = tmp_path / "marks"
    marks.mkdir()

    def kill_victim() -> None:
        """Kill the victim as soon as it has started a run (within 20 s)."""
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline:
            if any(f".{victim.pid}." in p.name for p in marks.iterdir()):
                os.kill(victim.pid, signal.SIGKILL)
                return
            time.sleep(0.01)

    killer = threading.Thread(target=kill_victim, daemon=True)
    killer.start()
    runs = [{"x": x, "sleep": 0.5, "marks": str(marks)} for x in range(6)]
    result = run_sweep(runs, slow, tmp_path / "out", scheduler=address, progress=False)
    killer.join(timeout=1)
    assert victim.wait(timeout=5) == -signal.SIGKILL
    assert result.counts == {"completed": 6}
    assert sorted(row["x"] for row in result.rows) == list(range(6))
    # The victim died in its first run, so every row was computed by the survivor.
    assert {row["pid"] for row in result.rows} == {survivor_pid}
    assert calls(marks) >= 7  # the killed run was started again
    _, rows = read_csv(tmp_path / "out" / "results.csv")
    assert len(rows) == 6


def test_worker_deaths_beyond_retries_give_a_stopped_row(tmp_path):
    """A task whose worker dies more often than --retries (0 here) becomes a stopped row
    naming KilledWorker; the other runs complete."""
    runs = [{"x": x, "die": 2, "sleep": 0.1} for x in range(4)]
    result = run_sweep(runs, die_if, tmp_path, workers=2, retries=0, progress=False)
    assert result.counts == {"completed": 3, "stopped": 1}
    (stopped,) = [row for row in result.rows if row["outcome"] == "stopped"]
    assert stopped["x"] == 2 and stopped["reason"].startswith("KilledWorker: ")
    assert stopped["wall_time"] is None
    assert all(row["y"] == row["x"] ** 2 for row in result.rows if row["x"] != 2)


def test_raising_fn_gives_stopped_rows(tmp_path):
    """An exception in the run function gives a stopped row with a one-line
    "Type: message" reason; the other rows are unaffected."""
    runs = [{"x": x, "fail": 1} for x in (-1, 0, 1, 2)]
    result = run_sweep(runs, fail_if, tmp_path, workers=2, progress=False)
    assert result.counts == {"completed": 2, "fell": 1, "stopped": 1}
    by_x = {row["x"]: row for row in result.rows}
    assert by_x[1]["outcome"] == "stopped"
    assert by_x[1]["reason"] == "RuntimeError: x = 1 is the failing value (second line)"
    assert by_x[1]["y"] is None
    assert by_x[-1]["outcome"] == "fell" and by_x[-1]["y"] == 1
    assert by_x[2]["outcome"] == "completed" and by_x[2]["y"] == 4
    _, rows = read_csv(tmp_path / "results.csv")
    assert {r["reason"] for r in rows} == {"", by_x[1]["reason"]}


def test_rerun_skips_finished_rows(tmp_path):
    """A rerun with the same out dir calls fn only for the runs not in results.csv, counts the
    others as skipped and keeps the earlier rows; a new metric column appearing after a
    stopped first row keeps every row (in-process, workers=0)."""
    marks = tmp_path / "marks"
    marks.mkdir()
    out = tmp_path / "out"
    first = [{"x": x, "fail": 0, "marks": str(marks)} for x in range(4)]
    r1 = run_sweep(first, fail_if, out, workers=0, progress=False)
    assert calls(marks) == 4 and r1.counts == {"completed": 3, "stopped": 1}
    assert {row["worker"] for row in r1.rows} == {"local"}
    grown = first + [{"x": x, "fail": 0, "marks": str(marks)} for x in (4, 5)]
    r2 = run_sweep(grown, fail_if, out, workers=0, progress=False)
    assert calls(marks) == 6  # fn called again only for x = 4, 5
    assert (r2.done, r2.skipped) == (2, 4)
    assert r2.counts == {"completed": 5, "stopped": 1}
    assert [row["x"] for row in r2.rows] == list(range(6))
    assert [row["y"] for row in r2.rows[1:]] == [x * x for x in range(1, 6)]
    header, rows = read_csv(out / "results.csv")
    assert header[:1] == ["id"] and header[-2:] == ["wall_time", "worker"] and "y" in header
    assert len(rows) == 6
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["totals"]["skipped"] == 4 and meta["totals"]["done"] == 2
    assert len(meta["history"]) == 1 and meta["history"][0]["totals"]["done"] == 4
    r3 = run_sweep(grown, fail_if, out, workers=0, progress=False)
    assert calls(marks) == 6 and (r3.done, r3.skipped) == (0, 6)
    assert r3.rows == r2.rows  # rows read back from the CSV equal the rows as computed


def test_rerun_with_other_parameters_under_the_same_ids_is_refused(tmp_path):
    """A finished run is reused only when its stored parameters equal the new ones: the same
    ids with another value (here: a push map cell walked without, then with, adaptation)
    raise SweepSetupError naming the file, the run and the parameter, before any run."""
    from biped_drake.sweep import SweepSetupError

    marks = tmp_path / "marks"
    marks.mkdir()
    out = tmp_path / "out"
    runs = {f"c{x}": {"x": x, "fail": 0, "marks": str(marks), "mode": False} for x in range(3)}
    run_sweep(runs, fail_if, out, workers=0, progress=False)
    other = {rid: {**p, "mode": True} for rid, p in runs.items()}
    with pytest.raises(SweepSetupError, match=r"results\.csv holds run 'c0' .*mode: false != true"):
        run_sweep(other, fail_if, out, workers=0, progress=False)
    assert calls(marks) == 3
    again = run_sweep(runs, fail_if, out, workers=0, progress=False)  # same parameters: reused
    assert (again.done, again.skipped) == (0, 3) and calls(marks) == 3


def test_sweep_scripts_refuse_an_unusable_out_folder(tmp_path):
    """The sweep scripts: an --out folder whose results.csv is not a sweep's is one line on
    stderr and exit status 2 (the same SweepSetupError as other parameters under the same
    ids, tested above)."""
    root = Path(__file__).resolve().parents[1]
    bogus = tmp_path / "bogus"
    bogus.mkdir()
    (bogus / "results.csv").write_text("a,b\n")
    for script in ("push_map.py", "terrain_sweep.py", "command_sweep.py"):
        proc = subprocess.run(
            [sys.executable, str(root / "diagrams" / script), "--workers", "0", "--out",
             str(bogus)],
            capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        assert proc.returncode == 2, (script, proc.stderr)
        assert proc.stderr.count("\n") == 1 and "not a sweep results file" in proc.stderr
        assert "Traceback" not in proc.stderr


def test_identical_cells_on_1_and_2_workers(tmp_path):
    """Identical cells give bitwise identical metrics (tolerance 0) within a sweep, on 1 and
    on 2 workers, and in-process: the engine adds no randomness (seeded numpy walks)."""
    runs = {f"r{i}": {"seed": 7 + i % 3, "scale": 0.5, "repeat": i} for i in range(9)}
    metrics = {}
    for workers in (0, 1, 2):
        result = run_sweep(runs, random_walk, tmp_path / f"w{workers}", workers, progress=False)
        assert result.counts == {"completed": 9}
        metrics[workers] = {r["id"]: (r["end"], r["max"], r["rms"]) for r in result.rows}
    assert metrics[0] == metrics[1] == metrics[2]
    for i in range(9):
        assert metrics[2][f"r{i}"] == metrics[2][f"r{i % 3}"]
    _, rows = read_csv(tmp_path / "w2" / "results.csv")
    assert {r["id"]: float(r["end"]) for r in rows} == {k: v[0] for k, v in metrics[1].items()}


def test_keyboard_interrupt_keeps_finished_rows(tmp_path):
    """Ctrl-C (SIGINT to the sweep's process) mid-sweep: the finished rows stay in
    results.csv, sweep.json says interrupted, exit_code is 130, the cluster's processes end,
    and a rerun does only the remaining runs. The sweep runs in a child process, so that the
    signal reaches the main thread running it whatever runs the tests (pytest-xdist)."""
    out = tmp_path / "out"
    n = 12
    code = (
        "import json, signal\n"
        # a process started with SIGINT ignored (e.g. a CI job run in the background by a
        # shell) keeps it ignored: a terminal's Ctrl-C reaches a process with the default
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "from biped_drake.sweep import run_sweep\n"
        "from biped_drake.sweep.testing import square\n"
        f"runs = [{{'x': x, 'sleep': 0.6}} for x in range({n})]\n"
        f"r = run_sweep(runs, square, {str(out)!r}, workers=1, progress=False)\n"
        "print(json.dumps({'interrupted': r.interrupted, 'exit_code': r.exit_code,"
        " 'done': r.done, 'remaining': len(r.remaining)}))\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + 120.0
        path = out / "results.csv"
        while not (path.is_file() and len(path.read_text().splitlines()) >= 2):
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() < deadline, "no row within 120 s"
            time.sleep(0.02)
        cluster = psutil.Process(proc.pid).children(recursive=True)  # its Dask processes
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr
    info = json.loads(stdout.strip().splitlines()[-1])
    assert info["interrupted"] and info["exit_code"] == 130, info
    done = info["done"]
    assert 1 <= done < n and info["remaining"] == n - done
    _, rows = read_csv(out / "results.csv")
    assert len(rows) == done
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["interrupted"] is True and meta["totals"]["remaining"] == n - done
    _, alive = psutil.wait_procs(cluster, timeout=10)
    assert not [p for p in alive if "resource_tracker" not in " ".join(_cmdline(p))]
    runs = [{"x": x, "sleep": 0.6} for x in range(n)]
    again = run_sweep(runs, square, out, workers=0, progress=False)
    assert (again.done, again.skipped) == (n - done, done)
    assert again.counts == {"completed": n} and not again.interrupted


def test_progress_lines_on_stderr(tmp_path, capsys):
    """Progress goes to stderr, one "[sweep] k/n done (...), W workers, T s" line per run when
    stderr is not a terminal."""
    runs = [{"x": x, "fail": 0} for x in range(3)]
    run_sweep(runs, fail_if, tmp_path, workers=0)
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = [ln for ln in captured.err.splitlines() if " done" in ln and ": " in ln]
    assert lines[0].startswith("[sweep] 1/3 done (stopped 1), 1 worker, ")
    assert lines[-2].startswith("[sweep] 3/3 done (stopped 1), 1 worker, ")


def test_progress_rewrites_one_line_on_a_terminal():
    """On a terminal the progress line is rewritten in place (carriage return, erase to end of
    line), and closing ends it with a newline."""

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    stream = Terminal()
    show = Progress(5, stream=stream)
    show.update(2, {"completed": 1, "fell": 1}, 2, finished="abc fell")
    show.close()
    text = stream.getvalue()
    assert text.startswith("\r[sweep] 2/5 done (fell 1), 2 workers, ") and text.endswith("\n")
    assert "\x1b[K" in text and "abc" not in text


def test_nested_params_and_metrics(tmp_path):
    """fn gets the nested parameters as given; the CSV has dotted columns for nested
    parameters and metrics, numpy values as plain numbers and lists, a metric named like a
    parameter as result.<name>, and a non-dict result is a stopped row (in-process)."""
    runs = {"a": {"pose": {"x": 4}}, "b": {"pose": {"x": 1}, "bad": True}}
    result = run_sweep(runs, shift, tmp_path, workers=0, progress=False)
    header, rows = read_csv(tmp_path / "results.csv")
    assert header == [
        "id", "pose.x", "bad", "outcome", "reason", "x", "result.pose.x", "n", "v",
        "wall_time", "worker",
    ]  # fmt: skip
    a, b = (next(r for r in rows if r["id"] == k) for k in ("a", "b"))
    assert (a["pose.x"], a["x"], a["result.pose.x"], a["n"], a["v"]) == (
        "4",
        "5",
        "2.0",
        "4",
        "[0, 1]",
    )
    assert a["outcome"] == "completed" and a["bad"] == ""
    assert b["outcome"] == "stopped" and b["reason"] == (
        "TypeError: run function returned int, expected a dict"
    )
    assert result.rows[0]["v"] == [0, 1] and result.rows[0]["result.pose.x"] == 2.0
    meta = json.loads((tmp_path / "sweep.json").read_text())
    assert meta["runs"][0] == {"id": "a", "params": {"pose": {"x": 4}}}


def test_bad_inputs_raise(tmp_path):
    """Bad input raises at once: ValueError for no runs, a non-callable fn, bad options,
    duplicate ids, reserved names, non-JSON params or a malformed address; TimeoutError
    (within the 1 s connect timeout + 2 s) when nobody answers at the scheduler address."""
    with pytest.raises(ValueError, match="no runs"):
        run_sweep([], square, tmp_path)
    with pytest.raises(ValueError, match="callable"):
        run_sweep([{"x": 1}], "square", tmp_path)
    with pytest.raises(ValueError, match="workers must be >= 0"):
        run_sweep([{"x": 1}], square, tmp_path, workers=-1)
    with pytest.raises(ValueError, match="retries must be"):
        run_sweep([{"x": 1}], square, tmp_path, retries=1.5)
    with pytest.raises(ValueError, match="not both"):
        run_sweep([{"x": 1}], square, tmp_path, workers=1, scheduler="127.0.0.1:1")
    with pytest.raises(ValueError, match="same id"):
        run_sweep([{"x": 1}, {"x": 1}], square, tmp_path)
    with pytest.raises(ValueError, match="reserved"):
        run_sweep([{"x": 1, "worker": 2}], square, tmp_path)
    with pytest.raises(ValueError, match="JSON"):
        run_sweep([{"x": object()}], square, tmp_path)
    with pytest.raises(ValueError, match="bad Dask scheduler address"):
        run_sweep([{"x": 1}], square, tmp_path / "a", scheduler="nonsense", progress=False)
    start = time.monotonic()
    with pytest.raises(TimeoutError, match="no Dask scheduler answered at 127.0.0.1:1"):
        run_sweep([{"x": 1}], square, tmp_path / "b", scheduler="127.0.0.1:1", connect_timeout=1.0)
    assert time.monotonic() - start < 3.0  # [s] the timeout, plus 2 s of slack
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "results.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a sweep results file"):
        run_sweep([{"x": 1}], square, tmp_path / "c", workers=0)


def test_add_sweep_arguments():
    """add_sweep_arguments parses --workers/--scheduler/--out/--retries with defaults, and bad
    values (negative, not a number, both --workers and --scheduler, no --out) exit with 2."""
    parser = argparse.ArgumentParser()
    add_sweep_arguments(parser)
    args = parser.parse_args(["--out", "d"])
    assert (args.workers, args.scheduler, args.out, args.retries) == (None, None, Path("d"), 2)
    args = parser.parse_args(["--out", "d", "--scheduler", "tcp://h:8786", "--retries", "0"])
    assert (args.scheduler, args.retries) == ("tcp://h:8786", 0)
    assert parser.parse_args(["--out", "d", "--workers", "3"]).workers == 3
    for bad in (
        ["--out", "d", "--workers", "-1"],
        ["--out", "d", "--workers", "two"],
        ["--out", "d", "--retries", "-2"],
        ["--out", "d", "--workers", "2", "--scheduler", "h:1"],
        ["--out", "d", "--scheduler", ""],
        ["--workers", "2"],
    ):
        with pytest.raises(SystemExit) as exit_info:
            parser.parse_args(bad)
        assert exit_info.value.code == 2
    other = argparse.ArgumentParser()
    add_sweep_arguments(other, default_out="results/sweep")
    assert other.parse_args([]).out == Path("results/sweep")


def _script_module(name, monkeypatch):
    """Return diagrams/<name>.py imported as a module (registered while the test runs)."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "diagrams" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, name, module)  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_push_map_and_terrain_sweep_pass_the_arm_swing_to_the_walks(monkeypatch):
    """push_map.py and terrain_sweep.py with --arm-swing give walks whose config has
    gait.arm_swing on (and without it, params without the key: the runs' ids unchanged)."""
    from biped_drake.walking.task import config_from_params

    push_map = _script_module("push_map", monkeypatch)
    cell = push_map.Cell("50", 90.0, 3.3)
    on = push_map.params_of(cell, 2.0, "impulse", True, True)
    off = push_map.params_of(cell, 2.0, "impulse", True)
    assert "gait.arm_swing" not in off and on == off | {"gait.arm_swing": True}
    config = config_from_params(on)
    assert config.gait.arm_swing and config.gait.adaptation
    assert push_map.build_parser().parse_args(["--arm-swing"]).arm_swing
    terrain_sweep = _script_module("terrain_sweep", monkeypatch)
    assert terrain_sweep.build_parser().parse_args(["--arm-swing"]).arm_swing


def test_terrain_sweep_walks_blind_unless_known(monkeypatch):
    """terrain_sweep.py's walks are blind (issue 13's instrument); --known tells them."""
    from biped_drake.walking.task import config_from_params

    terrain_sweep = _script_module("terrain_sweep", monkeypatch)
    for argv, blind in (([], True), (["--known"], False)):
        (run,) = terrain_sweep.runs_of(terrain_sweep.build_parser().parse_args(argv), ["slope:8"])
        config = config_from_params(run)
        assert config.blind is blind and (config.known_terrain() is None) is blind


def test_terrain_sweep_tables_a_run_whose_task_raised(monkeypatch, tmp_path):
    """A terrain row whose walk task raised (a 'stopped' row with a reason and no end time)
    is drawn and tabled without its time, not a KeyError."""
    terrain_sweep = _script_module("terrain_sweep", monkeypatch)
    rows = [
        {"terrain": "step:0.02", "outcome": "stopped", "reason": "FileNotFoundError: x"},
        {"terrain": "step:-0.02", "outcome": "fell", "end_time": 4.25, "reason": "tilt"},
        {"terrain": "slope:2", "outcome": "completed", "end_time": 10.0, "mean_speed": 0.25},
    ]
    assert terrain_sweep._at(rows[0]) == "" and terrain_sweep._at(rows[1]) == " 4.2 s"
    out = terrain_sweep.plot(rows, 0.25, tmp_path / "t.png", "impulse")
    assert Path(out).stat().st_size > 0


def test_sweeps_pass_the_step_timing_and_any_setting_to_the_walks(monkeypatch, capsys):
    """--step-timing and --set KEY=VALUE (repeatable, YAML values) reach every walk's params
    and config; --step-timing without --adaptation, an unknown field or a bad value is one
    line on stderr and exit status 2 before any walk."""
    from biped_drake.walking.task import config_from_params

    argv = ["--adaptation", "--step-timing", "--set", "posture.push_yield=0",
            "--set", "gait.min_swing=0.3"]  # fmt: skip
    push_map = _script_module("push_map", monkeypatch)
    args = push_map.build_parser().parse_args(argv)
    assert dict(args.set) == {"posture.push_yield": 0, "gait.min_swing": 0.3}
    from biped_drake.cli import controller_label

    label = ", step adjustment, step timing, posture.push_yield=0, gait.min_swing=0.3"
    assert controller_label(args) == label  # the figures' titles
    assert controller_label(push_map.build_parser().parse_args([])) == ""
    cell = push_map.Cell("50", 90.0, 3.3)
    params = push_map.params_of(cell, 2.0, "impulse", True, step_timing=True) | dict(args.set)
    config = config_from_params(params)
    assert config.gait.step_timing and config.posture.push_yield == 0.0
    assert config.gait.min_swing == 0.3
    terrain_sweep = _script_module("terrain_sweep", monkeypatch)
    (run,) = terrain_sweep.runs_of(terrain_sweep.build_parser().parse_args(argv), ["slope:8"])
    config = config_from_params(run)
    assert config.gait.step_timing and config.posture.push_yield == 0.0
    for module in (push_map, terrain_sweep):
        for bad, says in (
            (["--step-timing"], "needs --adaptation"),
            (["--set", "posture.nope=1"], "posture.nope: unknown config field"),
            (["--set", "posture.push_yield=2"], "posture.push_yield: must be in [0, 1]"),
            (["--set", "push_yield"], "expected KEY=VALUE"),
            (["--set", "gait.ground_estimate=true"], "needs gait.touchdown: contact"),
        ):
            with pytest.raises(SystemExit) as exit_info:
                module.main(bad + ["--workers", "0"])
            err = capsys.readouterr().err
            assert exit_info.value.code == 2 and says in err and err.count("\n") == 1, err
        # a --set checked together with the flags: valid with --touchdown contact
        from biped_drake.cli import settings_of

        parser = module.build_parser()
        args = parser.parse_args(["--touchdown", "contact", "--set", "gait.ground_estimate=true"])
        assert settings_of(parser, args) == {"gait.ground_estimate": True}
