"""The validation cases (issue: accuracy against analytic solutions and
experiment, and where methods fail) at CI resolutions: every bound the report
states is asserted here. Every group runs its runs as tasks on the sweep
engine; here, as in `sphflow validate`, on one LocalCluster that the groups
share (tests/test_sweep.py calls a group on a cluster of its own too)."""

import json

import pytest

from sphflow.studies.engine import available_cores, local_cluster
from sphflow.validation import CASES, run_all, write_report

#: Per group, its cluster's start included for the first: the stability
#: group, the longest, takes about 130 s on two cores.
GROUP_TIMEOUT = 300


@pytest.fixture(scope="module")
def engine():
    """The address of a LocalCluster of a worker per core, a thread per run."""
    with local_cluster(workers=available_cores(), threads_per_run=1) as address:
        yield address


#: tests/test_spheric_test2.py makes the same quick 3D run (minutes on two
#: cores) and asserts the rows its group bounds at that size (the arrival at
#: P1, the levels H3 and H4); running it twice would double the suite's
#: longest test for nothing.
ASSERTED_ELSEWHERE = ("spheric_test2",)


@pytest.mark.slow
@pytest.mark.timeout(GROUP_TIMEOUT)
@pytest.mark.parametrize("group", [name for name in CASES if name not in ASSERTED_ELSEWHERE])
def test_validation_case(group, tmp_path, engine):
    results = CASES[group](tmp_path, True, scheduler=engine, threads_per_run=1)
    assert results, "a case group must produce rows"
    for r in results:
        print(r)
    failed = [str(r) for r in results if r.passed is False]
    assert not failed, "\n".join(failed)
    for r in results:
        if r.chart:
            assert (tmp_path / r.chart).stat().st_size > 10_000, r.chart


@pytest.mark.timeout(GROUP_TIMEOUT)
def test_report_has_the_table_and_the_charts(tmp_path, engine):
    results = run_all(tmp_path, quick=True, only=["conservation"], progress=False, scheduler=engine)
    results[0].chart = "some_chart.png"
    write_report(results, tmp_path, quick=True)
    report = (tmp_path / "report.md").read_text()
    assert "| case | reference | metric | value | tolerance | result | resolution | wall time [s] |" in report
    assert report.count("| pass |") == sum(r.passed is True for r in results) == 2
    assert "![some_chart](some_chart.png)" in report
    data = json.loads((tmp_path / "results.json").read_text())
    assert len(data["results"]) == len(results) and data["quick"] is True


def test_unknown_case_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="unknown validation case"):
        run_all(tmp_path, quick=True, only=["nope"], progress=False)
    assert write_report([], tmp_path, True).exists()


@pytest.mark.slow
@pytest.mark.timeout(90)
def test_bad_engine_options_of_validate_give_one_clear_line(tmp_path):
    import subprocess
    import sys

    # (An unreachable scheduler: the sweep's test; validate joins it the same way, studies.engine.connect.)
    cores = available_cores()
    for args, message in ((["--workers", "0"], "workers: must be a whole number of at least 1, got 0"),
                          (["--threads-per-run", str(cores + 1)], f"threads_per_run: {cores + 1} is more than the {cores} cores here"),
                          (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "workers: a scheduler given by address has the workers")):
        done = subprocess.run([sys.executable, "-m", "sphflow.cli", "validate", "--quick", "--only", "conservation", "--out",
                               str(tmp_path / "x"), *args], capture_output=True, text=True, timeout=60)
        assert done.returncode == 2, done.stderr
        assert done.stderr.count("\n") == 1 and done.stderr.startswith("sphflow: error: ") and message in done.stderr, done.stderr
        assert not (tmp_path / "x").exists()
    help_text = subprocess.run([sys.executable, "-m", "sphflow.cli", "validate", "--help"], capture_output=True, text=True).stdout
    for option in ("--scheduler ADDRESS", "--workers WORKERS", "--threads-per-run THREADS_PER_RUN"):
        assert option in help_text


def test_comparing_two_reports_names_every_field_that_moved():
    from sphflow.validation.compare import differences

    row = {"case": "c", "metric": "m", "value": 0.1, "tolerance": 0.2, "wall_s": 1.0, "details": {"rate": 3.0}}
    timing = {"case": "c", "metric": "particle-steps per second", "value": 1e6, "tolerance": None, "wall_s": 1.0, "details": {}}
    other = {"case": "d", "metric": "m", "value": 0.5, "tolerance": None, "wall_s": 1.0, "details": {}}
    # Wall times and timing rows are the machine's; the rest must match to the last bit.
    assert differences([row, timing, other], [{**row, "wall_s": 9.0}, {**timing, "value": 2e6}]) == []
    moved = differences([row], [{**row, "value": 0.10000000000000003, "details": {"rate": 3.0000000000000004}}])
    assert moved == ["c: m: details: {'rate': 3.0} -> {'rate': 3.0000000000000004}", "c: m: value: 0.1 -> 0.10000000000000003"]
    with pytest.raises(ValueError, match="rows do not pair up"):
        differences([row], [{**row, "metric": "n"}])
