"""examples/python/sweep_dask.py on a 2-worker LocalCluster: its rows equal `fbrms sweep`'s
for the same SPEC to 1e-12 relative (the FMU takes the native run's steps, so in practice
bit for bit), failed runs are rows on both, a SPEC the FMU cannot express is refused, and
each worker's memory stays flat over its runs."""

import csv
import json
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "examples" / "python" / "sweep_dask.py"
sys.path.insert(0, str(SCRIPT.parent))
import sweep_dask  # noqa: E402  (its formatting helpers only; the runs go through the script)

TIMEOUT_S = 600


def fbrms():
    return sweep_dask.find_fbrms(None)


def read_rows(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def run_both(tmp_path, spec_text, workers=2):
    spec = tmp_path / "spec.json"
    spec.write_text(spec_text)
    native = subprocess.run([fbrms(), "sweep", str(spec), "--out", str(tmp_path / "native")], capture_output=True, text=True, timeout=TIMEOUT_S)
    assert native.returncode == 0, native.stderr
    dask = subprocess.run([sys.executable, str(SCRIPT), str(spec), "--out", str(tmp_path / "dask"), "--workers", str(workers)], capture_output=True, text=True, timeout=TIMEOUT_S)
    assert dask.returncode == 0, dask.stderr + dask.stdout
    return read_rows(tmp_path / "native" / "sweep.csv"), read_rows(tmp_path / "dask" / "sweep.csv"), json.loads((tmp_path / "dask" / "sweep.json").read_text())


def assert_rows_equal(native, dask):
    (n_header, n_rows), (d_header, d_rows) = native, dask
    assert d_header == n_header
    assert len(d_rows) == len(n_rows)
    status = n_header.index("status")
    for n, d in zip(n_rows, d_rows):
        assert d[:2] == n[:2] and d[status] == n[status], (n, d)
        for name, a, b in zip(n_header[2:status], n[2:status], d[2:status]):
            if a == "" or b == "":
                assert a == b, (name, n, d)
                continue
            x, y = float(a), float(b)
            assert abs(x - y) <= 1e-12 * max(abs(x), abs(y)), (name, n[:2], x, y)
        if n[status] == "error":
            assert d[status + 1], "a failed run carries its message"


def test_grid_rows_equal_fbrms_sweep_on_a_two_worker_cluster(tmp_path):
    # Every law over a 3 x 2 grid of 4 s runs: 30 runs, 15 per worker.
    spec = json.dumps({"laws": ["none", "mbdf", "bedp", "lqr", "coupled"], "duration": 4, "grid": {"gains.lqr_weight": [3e-4, 1e-3, 3e-3], "system.links[2].mass": "400:500:2"}})
    native, dask, summary = run_both(tmp_path, spec)
    assert_rows_equal(native, dask)
    assert all(r[native[0].index("status")] == "ok" for r in native[1])
    assert summary["workers"] == 2 and summary["runs"] == 30 and summary["failed_runs"] == 0
    # Both workers ran, each on one FMU instance reset between runs.
    memory = summary["memory_per_worker"]
    assert len(memory) == 2 and sum(m["runs"] for m in memory.values()) == 30


def test_the_text_is_the_same_file_as_fbrms_sweep_writes(tmp_path):
    # Equal to the bit: the FMU takes the native run's steps, and the numbers are written
    # in the same shortest round-trip form.
    spec = json.dumps({"laws": ["bedp", "lqr"], "duration": 3, "grid": {"gains.kp": [150, 250]}})
    run_both(tmp_path, spec)
    rows = (tmp_path / "dask" / "sweep.csv").read_text()
    assert rows == (tmp_path / "native" / "sweep.csv").read_text()
    # `fbrms sweep` on the Dask runner's directory finds every row, runs nothing, draws the
    # figures and keeps the runner's sweep.json.
    again = subprocess.run([fbrms(), "sweep", str(tmp_path / "spec.json"), "--out", str(tmp_path / "dask")], capture_output=True, text=True, timeout=TIMEOUT_S)
    assert again.returncode == 0, again.stderr
    assert "0 this time" in again.stdout, again.stdout
    assert (tmp_path / "dask" / "sweep.csv").read_text() == rows
    assert json.loads((tmp_path / "dask" / "sweep.json").read_text())["runner"] == "examples/python/sweep_dask.py"
    assert sorted(p.name for p in (tmp_path / "dask").glob("sweep_*.svg")), "the 1-D grid's figures"


def test_free_vibration_monte_carlo_and_a_failing_point(tmp_path):
    spec = json.dumps({"laws": ["bedp", "lqr"], "case": "free-vibration", "duration": 2, "monte_carlo": {"samples": 4, "seed": 3, "vary": {"system.base_stiffness[2]": {"normal": [39321, 3932]}, "system.links[2].mass": {"uniform": [400, 500]}}}})
    (tmp_path / "fv").mkdir()
    native, dask, _ = run_both(tmp_path / "fv", spec)
    assert_rows_equal(native, dask)
    # Beyond reach within the run (refused as the run starts: fmi2ExitInitializationMode on
    # the FMU), and a negative mass (refused when planned).
    failing = json.dumps({"laws": ["lqr"], "duration": 5, "grid": {"trajectory.period": [6], "trajectory.amplitude_y": [0.08], "trajectory.amplitude_x": [0.03, 2.5], "system.links[2].mass": [456.53, -1]}})
    (tmp_path / "bad").mkdir()
    native, dask, summary = run_both(tmp_path / "bad", failing)
    assert_rows_equal(native, dask)
    status = native[0].index("status")
    assert [r[status] for r in dask[1]] == ["ok", "error", "error", "error"] and summary["failed_runs"] == 3
    assert "unreachable" in dask[1][2][status + 1] and "mass" in dask[1][1][status + 1], dask[1]


def test_a_spec_the_fmu_cannot_express_is_refused_per_point(tmp_path):
    params = json.loads(subprocess.run([fbrms(), "defaults"], capture_output=True, text=True, check=True).stdout)
    params["controller_system"] = params["system"]
    (tmp_path / "mismatch.json").write_text(json.dumps(params))
    spec = json.dumps({"laws": ["lqr"], "duration": 0.2, "params": "mismatch.json", "grid": {"controller_system.base_stiffness[0]": [1600, 1900]}})
    (tmp_path / "spec.json").write_text(spec)
    run = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "spec.json"), "--out", str(tmp_path / "dask"), "--workers", "1"], capture_output=True, text=True, timeout=TIMEOUT_S)
    assert run.returncode == 0, run.stderr
    header, rows = read_rows(tmp_path / "dask" / "sweep.csv")
    status = header.index("status")
    assert [r[status] for r in rows] == ["error", "error"]
    assert all("controller_system" in r[status + 1] for r in rows)


# One FMU instance reset between runs, outside Dask (fmpy's logger proxy keeps the last
# logger installed in a process-wide static, so a custom logger gets its own process).
SESSION_SCRIPT = """
import json, sys, tempfile
import psutil
sys.path.insert(0, sys.argv[2])
import sweep_dask
from fmpy import extract
plan = json.load(open(sys.argv[1] + "/fmu_plan.json"))
session = sweep_dask.FmuSession(extract(sys.argv[1] + "/FBRMS.fmu", unzipdir=tempfile.mkdtemp()), plan)
rss = []
for point in plan["points"] * 3:
    values, error = session.run(point, plan["laws"][0])
    assert error is None, error
    rss.append(psutil.Process().memory_info().rss)
print(json.dumps(rss))
"""


def test_one_instance_reset_between_runs_keeps_its_memory(tmp_path):
    # 300 runs on one instance: after the first (the model's first evaluation, caches), the
    # process's resident memory does not move.
    (tmp_path / "spec.json").write_text(json.dumps({"laws": ["coupled"], "duration": 0.1, "grid": {"gains.kp": "150:250:100"}}))
    planned = subprocess.run([fbrms(), "sweep", str(tmp_path / "spec.json"), "--out", str(tmp_path / "plan"), "--fmu-plan"], capture_output=True, text=True)
    assert planned.returncode == 0, planned.stderr
    run = subprocess.run([sys.executable, "-c", SESSION_SCRIPT, str(tmp_path / "plan"), str(SCRIPT.parent)], capture_output=True, text=True, timeout=TIMEOUT_S)
    assert run.returncode == 0, run.stderr
    rss = json.loads(run.stdout)
    assert len(rss) == 300
    growth = rss[-1] - rss[20]
    assert growth <= 256 * 1024, f"{growth / 1024:.0f} KiB more after 300 runs than after 20"


def test_memory_per_worker_is_flat_over_the_sweep(tmp_path):
    # 600 short runs on 2 workers in tasks of 10 runs: after the first tasks (imports, the
    # FMU's first instance), a worker's resident memory stays put. Dask's own bookkeeping
    # (a few KiB per task, bounded logs) is what remains, which is why runs go in chunks.
    spec = json.dumps({"laws": ["lqr", "bedp"], "duration": 0.2, "grid": {"gains.kp": "150:250:300"}})
    (tmp_path / "spec.json").write_text(spec)
    run = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "spec.json"), "--out", str(tmp_path / "dask"), "--workers", "2", "--chunk", "10"], capture_output=True, text=True, timeout=TIMEOUT_S)
    assert run.returncode == 0, run.stderr
    memory = json.loads((tmp_path / "dask" / "sweep.json").read_text())["memory_per_worker"]
    assert sum(m["runs"] for m in memory.values()) == 600
    for worker, m in memory.items():
        samples = m["rss_samples"]
        assert len(samples) >= 10, (worker, m["runs"])
        settled = samples[len(samples) // 4]
        growth = samples[-1][1] - settled[1]
        runs = samples[-1][0] - settled[0]
        assert growth < 2**20, f"{worker}: {growth / 2**20:.2f} MiB more after {runs} more runs"


# What Rust's `{v}` (in [1e-5, 1e15), and zero) and `{v:e}` (outside) print for these values.
RUST_FORMS = [(0.0, "0"), (-0.0, "-0"), (1.0, "1"), (1748.0, "1748"), (0.1 + 0.2, "0.30000000000000004"), (1e-5, "0.00001"), (2.5e-5, "0.000025"),
              (9.99e-6, "9.99e-6"), (3e-7, "3e-7"), (1e15, "1e15"), (6.02e23, "6.02e23"), (-1.234e-300, "-1.234e-300"), (1e300, "1e300"), (123456.789, "123456.789")]


@pytest.mark.parametrize("value,rust", RUST_FORMS)
def test_numbers_are_written_as_fbrms_writes_them(value, rust):
    text = sweep_dask.number(value)
    assert text == rust
    assert float(text) == value
