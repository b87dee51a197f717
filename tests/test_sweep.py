"""Studies on dask.distributed: a sweep's runs equal the same runs made
directly, bit for bit, on a LocalCluster and on a scheduler and workers
started as processes of their own; re-running skips; a diverging run and a
killed worker do not stop the sweep; bad input gives one clear line.

Every run is a tiny dam break (a 0.25 m column at dx = 0.05: 50 fluid
particles), so that the runs take a fraction of a second and the time goes
to Dask starting and stopping."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import sphflow
from sphflow.scenarios import REGISTRY
from sphflow.studies import cross_product, local_layout, parse_param
from sphflow.studies.results import observed_orders, pareto_front

pytestmark = pytest.mark.slow

CASE = REGISTRY["dam-break"]
TINY = {"width": [0.25], "tank_length": [1.0]}
T_END = 0.1
FRAMES = 4


def _default_sigint() -> None:
    """In the child, before Python starts: SIGINT back to its default. A
    shell's background job (nohup, &) starts with SIGINT ignored, and Python
    keeps an ignored SIGINT ignored, so Ctrl-C could not be tested there."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def direct_run(settings: dict, out: Path) -> dict:
    """The same run made without the sweep, as a user would."""
    scene = CASE.builder(**settings)
    return sphflow.run(scene, out, T_END, n_frames=FRAMES, progress=False, probes=CASE.probes(scene), picture=False)


def last_frame(run_dir: Path) -> bytes:
    return sorted((run_dir / "frames").glob("frame_*.vtp"))[-1].read_bytes()


def assert_rows_equal_direct_runs(result, out: Path, tmp_path: Path) -> None:
    for row in result.rows:
        assert row["status"] == "completed", row
        direct_dir = tmp_path / f"direct-{row['key']}"
        direct = direct_run(row["settings"], direct_dir)
        swept = result.summaries[row["key"]]
        for name in ("n_particles", "n_steps", "t_end", "dt_min", "dt_max", "max_density_deviation"):
            assert swept[name] == direct[name], name
        assert row["errors"] == CASE.errors(direct) and row["errors"]["front_deviation"] > 0
        assert swept["front"]["shifted"]["Z_sim"] == list(direct["front"]["shifted"]["Z_sim"])
        assert last_frame(out / "runs" / row["key"]) == last_frame(direct_dir)


def test_local_cluster_sweep_equals_direct_runs_and_writes_its_results(tmp_path):
    out = tmp_path / "study"
    params = {**TINY, "dx": [0.0625, 0.05], "alpha": [0.05, 0.1]}
    result = sphflow.sweep("dam-break", params, out_dir=out, t_end=T_END, n_frames=FRAMES, workers=2, threads_per_run=1,
                           progress=False)
    assert len(result.rows) == 4 and result.reused == 0
    assert [(r["settings"]["dx"], r["settings"]["alpha"]) for r in result.rows] == [(0.0625, 0.05), (0.0625, 0.1), (0.05, 0.05),
                                                                                     (0.05, 0.1)]
    # two worker processes shared the four runs
    assert len({r["worker"] for r in result.rows}) == 2
    assert_rows_equal_direct_runs(result, out, tmp_path)
    table = json.loads((out / "sweep.json").read_text())
    assert len(table["rows"]) == 4 and table["rows"][0]["error.front_deviation"] == result.rows[0]["errors"]["front_deviation"]
    csv_lines = (out / "sweep.csv").read_text().splitlines()
    assert len(csv_lines) == 5 and "particle_steps_per_s" in csv_lines[0] and "error.front_deviation" in csv_lines[0]
    for name in ("convergence.png", "speed_accuracy.png"):
        assert (out / name).stat().st_size > 10_000, name
    report = (out / "report.md").read_text()
    assert "Observed order of convergence in dx" in report and "Pareto front" in report and "4 completed" in report


def test_rerunning_skips_complete_runs_and_reruns_an_unfinished_one(tmp_path):
    out = tmp_path / "study"
    params = {**TINY, "dx": [0.0625, 0.05]}
    first = sphflow.sweep("dam-break", params, out_dir=out, t_end=T_END, n_frames=FRAMES, workers=1, progress=False)
    stamps = {r["key"]: (out / "runs" / r["key"] / "result.json").stat().st_mtime_ns for r in first.rows}
    again = sphflow.sweep("dam-break", params, out_dir=out, t_end=T_END, n_frames=FRAMES, workers=1, progress=False)
    assert again.reused == 2 and again.rows == first.rows
    assert {k: (out / "runs" / k / "result.json").stat().st_mtime_ns for k in stamps} == stamps
    # A run that never finished (a killed worker, Ctrl-C) has no result.json:
    # the next sweep runs it afresh, and only it.
    unfinished = first.rows[1]["key"]
    (out / "runs" / unfinished / "result.json").unlink()
    sorted((out / "runs" / unfinished / "frames").glob("frame_*.vtp"))[-1].write_text("cut short")
    third = sphflow.sweep("dam-break", params, out_dir=out, t_end=T_END, n_frames=FRAMES, workers=1, progress=False)
    assert third.reused == 1 and third.rows[1]["status"] == "completed"
    assert third.summaries[unfinished]["n_steps"] == first.summaries[unfinished]["n_steps"]
    assert last_frame(out / "runs" / unfinished).startswith(b"<?xml")


def test_a_diverging_run_is_recorded_and_the_others_complete(tmp_path):
    out = tmp_path / "study"
    # fixed_dt = 5 ms is far above the CFL limit at dx = 0.05 (about 0.3 ms)
    # The third is a column (n^2 = 1.2) that Martin & Moyce's data does not cover: it completes without an error measure;
    # its height, 0.32 m, is 6.4 spacings (and the tank's, twice that, 12.8): the builder takes 6 (13) and warns, and the
    # row keeps what it said.
    points = [{"width": 0.25, "tank_length": 1.0, "dx": 0.05, "fixed_dt": 0.005}, {"width": 0.25, "tank_length": 1.0, "dx": 0.05},
              {"width": 0.25, "height": 0.32, "tank_length": 1.0, "dx": 0.05}]
    result = sphflow.sweep("dam-break", points=points, out_dir=out, t_end=T_END, n_frames=FRAMES, workers=2, progress=False)
    diverged, completed, unmeasured = result.rows
    assert diverged["status"] == "diverged" and "diverged at step" in diverged["error"] and diverged["errors"] == {}
    assert completed["status"] == "completed" and completed["errors"]["front_deviation"] > 0
    assert unmeasured["status"] == "completed" and unmeasured["errors"] == {} and "no front comparison" in unmeasured["note"]
    assert unmeasured["warnings"] == ["height = 0.32 m is not a multiple of dx = 0.05 m; using 0.3 m",
                                      "tank_height = 0.64 m is not a multiple of dx = 0.05 m; using 0.65 m"]
    assert completed["warnings"] == []
    report = (out / "report.md").read_text()
    assert "2 completed, 1 diverged" in report and "diverged at step" in report
    assert "Completed runs without an error" in report and "n^2 = height / width = 1.2" in report
    assert "Warnings while building the scenes" in report
    # A divergence is a result: the next sweep does not run it again.
    assert sphflow.sweep("dam-break", points=points, out_dir=out, t_end=T_END, n_frames=FRAMES, progress=False).reused == 3


@pytest.fixture
def dask_processes(tmp_path):
    """A scheduler and a worker process (with its nanny, two worker processes
    of one thread) on 127.0.0.1, each a process of its own, stopped at the end."""
    from distributed import Client

    scheduler_file = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1"}
    common = ["--no-dashboard"]
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--scheduler-file", str(scheduler_file), *common], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 20
        address = ""
        while not address and time.monotonic() < deadline:
            # The scheduler writes its file in place: it may be there and not yet whole.
            try:
                address = json.loads(scheduler_file.read_text())["address"]
            except (OSError, ValueError, KeyError):
                time.sleep(0.1)
        assert address.startswith("tcp://127.0.0.1:")
        procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "2", "--nthreads",
                                       "1", "--host", "127.0.0.1", "--memory-limit", "0", *common], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        client = Client(address, timeout=10)
        try:
            client.wait_for_workers(2, timeout=20)
            yield address, client
        finally:
            # Asks the scheduler to stop its workers and itself: quicker than
            # a signal to each process, which is what follows where it did not.
            client.shutdown()
    finally:
        for proc in reversed(procs):
            proc.terminate()
        for proc in reversed(procs):
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=5)


def test_a_sweep_against_a_separately_started_scheduler_from_the_command_line(tmp_path, dask_processes):
    address, _ = dask_processes
    # Without --out, as in the README: the study goes to runs/dam-break-sweep.
    out = tmp_path / "runs" / "dam-break-sweep"
    done = subprocess.run([sys.executable, "-m", "sphflow.cli", "sweep", "dam-break", "--param", "width=0.25", "--param",
                           "tank-length=1.0", "--param", "dx=0.0625,0.05", "--t-end", str(T_END), "--frames", str(FRAMES),
                           "--scheduler", address, "--no-progress"], capture_output=True, text=True, timeout=35, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "2 runs (2 completed; 0 reused)" in done.stderr
    table = json.loads((out / "sweep.json").read_text())
    assert table["scheduler"] == address and len(table["rows"]) == 2
    for row in table["rows"]:
        key = row["key"]
        result = json.loads((out / "runs" / key / "result.json").read_text())
        direct = direct_run(result["row"]["settings"], tmp_path / f"direct-{key}")
        assert result["summary"]["n_steps"] == direct["n_steps"] and result["row"]["errors"] == CASE.errors(direct)
        assert last_frame(out / "runs" / key) == last_frame(tmp_path / f"direct-{key}")


def test_a_worker_killed_mid_task_is_retried_and_the_sweep_completes(tmp_path, dask_processes):
    address, client = dask_processes
    out = tmp_path / "study"
    # A run of a second or two (dx = 0.0125: 800 fluid particles to t = 0.3 s),
    # long enough to be killed in the middle.
    settings = {"width": 0.25, "tank_length": 1.0, "dx": 0.0125}
    killed: list[int] = []
    finished = threading.Event()

    def kill_the_worker_running_it() -> None:
        while not finished.is_set() and not killed:
            busy = [w for w, keys in client.processing().items() if keys]
            started = len(list((out / "runs").glob("*/frames/frame_*.vtp"))) >= 2
            if busy and started:
                pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
            time.sleep(0.02)

    killer = threading.Thread(target=kill_the_worker_running_it, daemon=True)
    killer.start()
    try:
        result = sphflow.sweep("dam-break", points=[settings], out_dir=out, t_end=0.3, n_frames=10, scheduler=address, progress=False)
    finally:
        finished.set()
        killer.join(timeout=5)
    assert killed, "the run finished before it could be killed"
    (row,) = result.rows
    assert row["status"] == "completed" and row["worker"].split(":")[-1] != str(killed[0])
    scene = CASE.builder(**settings)
    direct = sphflow.run(scene, tmp_path / "direct", 0.3, n_frames=10, progress=False, probes=CASE.probes(scene), picture=False)
    assert result.summaries[row["key"]]["n_steps"] == direct["n_steps"]
    assert last_frame(out / "runs" / row["key"]) == last_frame(tmp_path / "direct")


def sphflow_cli(*args, timeout=30):
    return subprocess.run([sys.executable, "-m", "sphflow.cli", *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("param, message", [
    ("dx0.04", "--param 'dx0.04': expected NAME=VALUE[,VALUE...], e.g. dx=0.04,0.02"),
    ("dx=0.04,,0.02", "--param 'dx=0.04,,0.02': expected NAME=VALUE[,VALUE...]"),
    ("alfa=0.1", "--param alfa: not a parameter of dam-break nor a solver setting (did you mean alpha?)"),
    ("kernel=gaussian", "--param kernel: expected one of wendland_c2, cubic_spline"),
    ("dx=fine", "--param dx: could not convert string to float: 'fine'"),
    ("density_window=0.5", "--param density_window: a pair or vector has no --param form; sweep it from Python"),
])
def test_bad_params_give_one_clear_line(tmp_path, param, message):
    done = sphflow_cli("sweep", "dam-break", "--param", param, "--out", str(tmp_path / "x"))
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("sphflow: error: ") and message in done.stderr, done.stderr
    assert not (tmp_path / "x").exists()


def test_an_unreachable_scheduler_gives_one_clear_line(tmp_path):
    from sphflow.studies import engine

    # a port on loopback that nothing listens on: the one a socket was just given and let go
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    done = sphflow_cli("sweep", "dam-break", "--param", "dx=0.05", "--scheduler", f"tcp://127.0.0.1:{port}", "--out",
                       str(tmp_path / "x"), timeout=engine.CONNECT_TIMEOUT_S + 25)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1, done.stderr
    assert done.stderr.startswith(f"sphflow: error: cannot reach the Dask scheduler at tcp://127.0.0.1:{port} within"), done.stderr


def test_the_points_and_the_layout():
    assert parse_param(CASE, "dx=0.04,0.02") == ("dx", [0.04, 0.02])
    assert parse_param(CASE, "kernel=cubic_spline") == ("kernel", ["cubic_spline"])
    assert parse_param(CASE, "h-over-dx=1.3") == ("h_over_dx", [1.3])
    assert parse_param(CASE, "shifting=0,1.5") == ("shifting", [0.0, 1.5])
    assert parse_param(CASE, "no-slip=false") == ("no_slip", [False])
    with pytest.raises(ValueError, match="threads"):
        parse_param(CASE, "threads=2")
    assert cross_product({"a": [1, 2], "b": [3]}) == [{"a": 1, "b": 3}, {"a": 2, "b": 3}]
    assert local_layout(None, None, cores=2, n_runs=4) == (2, 1)
    assert local_layout(1, None, cores=2, n_runs=4) == (1, 2)
    assert local_layout(None, 2, cores=2, n_runs=4) == (1, 2)
    assert local_layout(None, None, cores=8, n_runs=3) == (3, 1)
    with pytest.raises(ValueError, match="exceeds the 2 cores"):
        local_layout(2, 2, cores=2, n_runs=4)
    with pytest.raises(ValueError, match="workers = 3 exceeds the 2 cores"):
        local_layout(3, None, cores=2, n_runs=4)
    orders = observed_orders([0.04, 0.02, 0.01], [0.4, 0.1, 0.025])
    assert orders["fit"] == pytest.approx(2.0) and [p["order"] for p in orders["pairwise"]] == pytest.approx([2.0, 2.0])
    assert pareto_front([(1.0, 0.5), (2.0, 0.6), (3.0, 0.1), (0.5, 0.9)]) == [3, 0, 2]
    # A sweep's extra probes travel to the workers by name: a module-level function, never a lambda.
    from sphflow.scenarios.dam_break.validation import validation_probes
    from sphflow.studies.points import probes_name

    assert probes_name(validation_probes) == "sphflow.scenarios.dam_break.validation:validation_probes"
    assert probes_name("sphflow.scenarios.channel:validation_probes") == "sphflow.scenarios.channel:validation_probes"
    for bad in (lambda scene: [], "sphflow.scenarios.channel:no_such_function", "no_colon"):
        with pytest.raises(ValueError, match="probes: .* not a module-level function"):
            probes_name(bad)


def test_ctrl_c_leaves_the_study_resumable(tmp_path):
    out = tmp_path / "study"
    # Four runs of about half a second on one worker: the interrupt lands after the first.
    args = ["sweep", "dam-break", "--param", "width=0.25", "--param", "tank-length=1.0", "--param", "dx=0.025,0.0245,0.024,0.0235",
            "--t-end", "0.3", "--frames", "10", "--workers", "1", "--out", str(out), "--no-progress"]
    proc = subprocess.Popen([sys.executable, "-m", "sphflow.cli", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)
    try:
        deadline = time.monotonic() + 25
        while not list((out / "runs").glob("*/result.json")) and time.monotonic() < deadline:
            time.sleep(0.02)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=5)
    assert proc.returncode == 130, stderr
    assert "sweep interrupted" in stderr and "run it again to resume" in stderr
    finished = len(list((out / "runs").glob("*/result.json")))
    assert 1 <= finished < 4
    table = json.loads((out / "sweep.json").read_text())
    assert table["interrupted"] is True and len(table["rows"]) == finished
    done = sphflow_cli(*args)
    assert done.returncode == 0, done.stderr
    assert f"4 runs (4 completed; {finished} reused)" in done.stderr


# A scene file's [sweep] table: a tiny dam break as a file of its own (a
# column 12 particles across), with a level probe, so that the runs carry a
# probe's data too.
SCENE_FILE = """
[scene]
dim = 2
dx = {dx}
t_end = 0.1
gravity = {gravity}

[solver]
alpha = {alpha}

[[fluid]]
box = {{ min = [0.0, 0.0], max = [0.5, 0.5] }}

[[wall]]
tank = {{ min = [0.0, 0.0], max = [1.5, 1.0] }}

[output]
frames = 4

[[probe]]
type = "level"
point = [0.1]
name = "level"
"""

SWEEP_TABLE = """
[sweep]
workers = 2
threads_per_run = 1

[[sweep.points]]
"scene.dx" = 0.035

[[sweep.points]]
scene.dx = 0.04                # a dotted key: the same name
"solver.alpha" = 0.05

[[sweep.points]]
"scene.gravity" = [0.0, -4.9]
"""

BASE = {"dx": 0.04, "gravity": [0.0, -9.81], "alpha": 0.1}


def test_a_scene_file_sweep_equals_the_runs_of_the_file_with_the_values_written_in(tmp_path):
    from sphflow.scenes.scene_file import load_scene_file

    scene_file = tmp_path / "tiny.toml"
    scene_file.write_text(SCENE_FILE.format(**BASE) + SWEEP_TABLE)
    out = tmp_path / "study"
    done = sphflow_cli("sweep", str(scene_file), "--out", str(out), "--no-progress", timeout=60)
    assert done.returncode == 0, done.stderr
    assert "3 runs (3 completed; 0 reused)" in done.stderr
    table = json.loads((out / "sweep.json").read_text())
    assert table["columns"][2:5] == ["scene.dx", "solver.alpha", "scene.gravity"] and len(table["rows"]) == 3
    assert len({r["worker"] for r in table["rows"]}) == 2  # the table's two workers shared them
    for row, values in zip(table["rows"], ({"dx": 0.035}, {"dx": 0.04, "alpha": 0.05}, {"gravity": [0.0, -4.9]})):
        direct_file = tmp_path / f"direct-{row['key']}.toml"
        direct_file.write_text(SCENE_FILE.format(**{**BASE, **values}))
        spec = load_scene_file(direct_file)
        scene = spec.scene()
        direct = sphflow.run(scene, tmp_path / f"direct-{row['key']}", spec.t_end, n_frames=spec.n_frames, frame_dt=spec.frame_dt,
                             progress=False, probes=spec.probes(scene), picture=False)
        swept = json.loads((out / row["run_dir"] / "result.json").read_text())
        assert swept["row"]["status"] == "completed"
        for name in ("n_particles", "n_steps", "t_end", "dt_min", "dt_max", "max_density_deviation"):
            assert swept["summary"][name] == direct[name], name
        assert swept["summary"]["params"]["dx"] == values.get("dx", BASE["dx"])
        assert swept["summary"]["level"]["samples"] == direct["level"]["samples"] > 4
        assert (out / row["run_dir"] / "level.csv").read_bytes() == (tmp_path / f"direct-{row['key']}" / "level.csv").read_bytes()
        assert last_frame(out / row["run_dir"]) == last_frame(tmp_path / f"direct-{row['key']}")
        assert (out / row["run_dir"] / "scene.toml").read_text() == scene_file.read_text()
    # The same study from Python, with its points from the table: every run reused.
    again = sphflow.sweep(scene_file, out_dir=out, progress=False)
    assert again.reused == 3 and [r["key"] for r in again.rows] == [r["key"] for r in table["rows"]]


@pytest.mark.parametrize("table, message", [
    ("[sweep]\nrepeats = 2\n", '[sweep] repeats = 2: unknown key (did you mean repeat?'),
    ("[sweep]\nrepeat = \"two\"\n[sweep.params]\n\"scene.dx\" = [0.05]\n", '[sweep] repeat = "two": expected a whole number'),
    ("[sweep]\nworkers = 0\n[sweep.params]\n\"scene.dx\" = [0.05]\n", "[sweep] workers = 0: expected a whole number >= 1"),
    ("[sweep]\nscheduler = 8786\n[sweep.params]\n\"scene.dx\" = [0.05]\n", "[sweep] scheduler = 8786: expected a string"),
    ("[sweep]\n", "[sweep] needs exactly one of params"),
    ("[sweep]\nworkers = 2\nscheduler = \"tcp://127.0.0.1:8786\"\n[sweep.params]\n\"scene.dx\" = [0.05]\n",
     '[sweep] workers = 2: not with scheduler = "tcp://127.0.0.1:8786"'),
    ("[sweep.params]\n\"scene.dxx\" = [0.05]\n", "[sweep] params scene.dxx = [0.05]: unknown setting (did you mean scene.dx?"),
    ("[sweep.params]\nsolver.alfa = [0.05]\n", "[sweep] params solver.alfa = [0.05]: unknown setting (did you mean solver.alpha?"),
    ("[sweep.params]\nalpha = [0.05]\n", "[sweep] params alpha = [0.05]: unknown setting (did you mean solver.alpha?"),
    ("[sweep.params]\n\"scene.t_end\" = [0.2]\n", "[sweep] params scene.t_end = [0.2]: not swept: a run's end time is the sweep's"),
    ("[sweep.params]\n\"scene.dx\" = 0.05\n", "[sweep] params scene.dx = 0.05: expected a non-empty list of values"),
    ("[sweep.params]\n\"scene.dx\" = [0.05, -0.01]\n", "[sweep] params scene.dx = -0.01: [scene] dx = -0.01: expected a positive number"),
    ("[sweep.params]\n\"solver.kernel\" = [\"gauss\"]\n", '[sweep] params solver.kernel = "gauss": [solver] kernel'),
    ("[[sweep.points]]\n\"scene.gravity\" = [1.0]\n", "[sweep] points #1 scene.gravity = [1.0]: [scene] gravity = [1.0]: expected a list of 2"),
    ("[sweep]\npoints = [1, 2]\n", "[sweep] points = [1, 2]: expected a non-empty array of tables"),
])
def test_bad_sweep_tables_give_one_line_naming_the_file_the_table_the_key_and_the_value(tmp_path, table, message):
    from sphflow.scenes.scene_file import load_scene_file

    scene_file = tmp_path / "tiny.toml"
    scene_file.write_text(SCENE_FILE.format(**BASE) + table)
    with pytest.raises((ValueError, TypeError)) as err:
        load_scene_file(scene_file)
    text = str(err.value)
    assert "\n" not in text and text.startswith("tiny.toml: ") and message in text, text


def test_a_scene_file_sweep_on_the_command_line_refuses_bad_input_in_one_line(tmp_path):
    scene_file = tmp_path / "tiny.toml"
    scene_file.write_text(SCENE_FILE.format(**BASE) + "[sweep.params]\n\"scene.dxx\" = [0.05]\n")
    for args, message in (([], "tiny.toml: [sweep] params scene.dxx = [0.05]: unknown setting"),
                          (["--param", "scene.c0=fast"], '--param scene.c0 = "fast": [scene] c0 = "fast": expected a number'),
                          (["--param", "dx=0.05"], "--param dx: unknown setting (did you mean scene.dx?")):
        text = SCENE_FILE.format(**BASE) + ("" if args else "[sweep.params]\n\"scene.dxx\" = [0.05]\n")
        scene_file.write_text(text)
        done = sphflow_cli("sweep", str(scene_file), *args, "--out", str(tmp_path / "x"))
        assert done.returncode == 2
        assert done.stderr.count("\n") == 1 and done.stderr.startswith("sphflow: error: ") and message in done.stderr, done.stderr
        assert not (tmp_path / "x").exists()


def test_a_scene_file_sweep_from_python_refuses_bad_arguments_by_name(tmp_path):
    scene_file = tmp_path / "tiny.toml"
    scene_file.write_text(SCENE_FILE.format(**BASE))
    cases = [({}, ValueError, "tiny.toml: no [sweep] table; add one"),
             ({"params": {"scene.dx": 0.05}}, ValueError, "params['scene.dx']: expected a non-empty list of values"),
             ({"params": {"scene.dxx": [0.05]}}, ValueError, "params: scene.dxx: unknown setting (did you mean scene.dx?"),
             ({"points": [{"solver.alpha": -1}]}, ValueError, "tiny.toml: points solver.alpha = -1: [solver] alpha"),
             ({"params": {"scene.dx": [0.05]}, "points": [{}]}, ValueError, "either params (a cross product) or points"),
             ({"params": {"scene.dx": [0.05]}, "probes": lambda scene: []}, ValueError, "probes: .* not a module-level function")]
    for kwargs, kind, message in cases:
        with pytest.raises(kind, match=message if "probes" in kwargs else re.escape(message)):
            sphflow.sweep(scene_file, out_dir=tmp_path / "x", progress=False, **kwargs)
    assert not (tmp_path / "x").exists()


def _strip_wall_times(row: dict) -> dict:
    """A validation row without its wall time (and the value of a timing row)."""
    row = {k: v for k, v in row.items() if k != "wall_s"}
    if row["metric"] == "particle-steps per second":
        row.pop("value")
    return row


def test_validate_runs_a_group_s_runs_as_tasks_of_a_separately_started_scheduler_and_gives_its_rows(tmp_path, dask_processes):
    from sphflow.validation import CASES

    address, client = dask_processes
    out = tmp_path / "validation"
    done = subprocess.run([sys.executable, "-m", "sphflow.cli", "validate", "--only", "conservation", "--quick", "--scheduler", address,
                           "--out", str(out)], capture_output=True, text=True, timeout=90)
    assert done.returncode == 0, done.stderr
    # Each of the group's two runs was one task, run by a worker of that
    # scheduler into its own directory, its result read back from there.
    study = out / "sweeps" / "conservation"
    tasks = json.loads((study / "tasks.json").read_text())
    assert tasks["scheduler"] == address and tasks["reused"] == 0
    assert [r["label"] for r in tasks["rows"]] == ["mass", "momentum"] and {r["status"] for r in tasks["rows"]} == {"completed"}
    worker_pids = set(client.run(os.getpid).values())
    assert {int(r["worker"].rsplit(":", 1)[1]) for r in tasks["rows"]} <= worker_pids
    for r in tasks["rows"]:
        assert (study / "runs" / r["key"] / "result.json").is_file()
    # The rows of the report are those of the group called directly (on a
    # LocalCluster of its own), bit for bit but for the wall times.
    reported = json.loads((out / "results.json").read_text())["results"]
    direct = CASES["conservation"](tmp_path / "direct", True)
    assert len(reported) == len(direct) == 2
    assert [_strip_wall_times(r) for r in reported] == [_strip_wall_times(r.to_dict()) for r in direct]


def test_calls_on_the_engine_come_back_bit_for_bit_skip_when_complete_and_record_a_failure(tmp_path):
    from sphflow.studies import Call, local_cluster, run_calls
    from sphflow.studies.calls import decode, encode
    from sphflow.validation.conservation import mass_run, momentum_run

    # What a call returns reads back as it was: NaN, infinities, arrays of any
    # dtype and shape, tuples, keys that are not strings, doubles to the last bit.
    value = {"a": np.array([[0.1, np.nan], [np.inf, -1e-300]]), "k": np.arange(3, dtype=np.int32), 1: (0.1 + 0.2, float("-inf")),
             "s": [np.float64(1 / 3), True, None, "x"]}
    back = decode(json.loads(json.dumps(encode(value))))
    assert back.keys() == value.keys() and back[1] == value[1] and back["s"] == value["s"]
    for name in ("a", "k"):
        assert back[name].dtype == value[name].dtype and back[name].tobytes() == value[name].tobytes()
    with pytest.raises(TypeError, match=r"value\['p'\]: PosixPath has no JSON form"):
        encode({"p": tmp_path})
    def in_a_script(*, threads, run_dir):
        return {}

    in_a_script.__module__, in_a_script.__qualname__ = "__main__", "in_a_script"
    for bad, kind, message in ((lambda: None, ValueError, "not a module-level function"),
                               (in_a_script, ValueError, "defined in the script being run"),
                               ("sphflow.validation.conservation:nope", ValueError, "cannot be imported"),
                               (momentum_run, ValueError, "'threads' is the engine's to give")):
        with pytest.raises(kind, match=message):
            Call(bad, {"n": 8, "steps": 10, "threads": 1} if bad is momentum_run else {})
    calls = [Call(momentum_run, {"n": 12, "steps": 20}, "box"), Call(mass_run, {"dx": -1.0, "t_end": 0.1}, "a bad spacing")]
    direct = momentum_run(n=12, steps=20, threads=None, run_dir=tmp_path)
    with local_cluster(workers=2, threads_per_run=1) as address:
        first = run_calls(calls, tmp_path / "study", scheduler=address, progress=False)
        again = run_calls(calls, tmp_path / "study", scheduler=address, progress=False)
    assert [r["status"] for r in first.rows] == ["completed", "failed"]
    assert "ValueError" in first.rows[1]["error"] and "dx" in first.rows[1]["error"] and first.values[1] is None
    assert first.values[0]["drift"] == direct["drift"]
    # The completed call is reused; the failed one was not written as complete and runs again.
    assert again.reused == 1 and again.values[0] == first.values[0] and again.rows[1]["status"] == "failed"
