"""Runs an `fbrms sweep` SPEC on a Dask cluster, with the closed-loop FMU under fmpy in the
workers, and writes the rows `fbrms sweep` writes.

    python examples/python/sweep_dask.py SPEC.json --out DIR [--scheduler ADDRESS]
                                         [--workers N] [--chunk RUNS] [--profile] [--fbrms PATH]

Without --scheduler it starts a LocalCluster of N single-threaded worker processes (all
cores by default). With --scheduler tcp://host:8786 it submits to a running cluster.

How it works:
1. `fbrms sweep SPEC --out DIR --fmu-plan` (the `fbrms` binary on this machine) writes
   DIR/FBRMS.fmu, the closed loop for the SPEC's arm, and DIR/fmu_plan.json: every point's
   FMU values (checked to express the point exactly; a SPEC that varies what the FMU cannot
   hold, such as the controller's own model, is refused per point), when to read which
   output and how each output becomes a column. The points and the Monte Carlo draws are
   `fbrms sweep`'s own, so nothing here re-implements the SPEC.
2. A worker plugin carries the FMU's bytes to every worker, extracts it once and keeps one
   FMU instance per worker thread: a run is fmi2Reset, the values set in initialization
   mode, one fmi2DoStep to each energy checkpoint and to the end, and the outputs read
   there. No shared file system is needed. A Dask task is a chunk of runs (about 8 tasks
   per worker), since Dask keeps a few kilobytes per task and a short run takes a
   millisecond.
3. DIR/sweep.csv gets one row per run (a failed run is a row with its message), sorted by
   point and law, numbers in the shortest form that reads back exactly, as `fbrms sweep`
   writes them; DIR/sweep.json the SPEC, the cluster, the timing and each worker's memory.

A real cluster: start `dask scheduler` on one machine and on each worker machine (x86-64
Linux, the FMU's only platform; the same Python with the packages of
tests/python/requirements.txt: fmpy, dask, distributed)

    DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False dask worker tcp://HOST:8786 --nthreads 1

(Dask's statistical profiler would grow each worker's memory for its first hour), then pass
--scheduler tcp://HOST:8786 here. The FMU travels with the plugin, so the workers need no
copy of it nor of this script. A worker with several threads gives each its own instance.
Running `fbrms sweep SPEC --out DIR` afterwards finds every row present and draws the
figures, keeping this runner's sweep.json.
"""

import argparse
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from ctypes import byref

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
PLUGIN_NAME = "fbrms-fmu"


def number(v):
    """The shortest decimal that reads back to the same float, as `fbrms sweep` writes it:
    positional in [1e-5, 1e15) (and for zero), else `<mantissa>e<exponent>`."""
    v = float(v)
    if v == 0.0 or 1e-5 <= abs(v) < 1e15:
        return np.format_float_positional(v, unique=True, trim="-")
    text = np.format_float_scientific(v, unique=True, trim="-", exp_digits=1)
    mantissa, exponent = text.split("e")
    return f"{mantissa}e{int(exponent)}"


def csv_field(text):
    text = str(text).replace("\n", " ").replace("\r", " ")
    if "," in text or '"' in text:
        return '"' + text.replace('"', '""') + '"'
    return text


def csv_line(fields):
    return ",".join(csv_field(f) for f in fields)


def find_fbrms(explicit):
    """The fbrms binary: --fbrms, $FBRMS, `fbrms` on the PATH, or this checkout's release build."""
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    for candidate in [explicit, os.environ.get("FBRMS"), shutil.which("fbrms"), target / "release" / "fbrms"]:
        if candidate and pathlib.Path(candidate).is_file():
            return str(candidate)
    sys.exit("sweep_dask.py: no fbrms binary: pass --fbrms PATH, set FBRMS, or build it with `cargo build --release`")


class FmuSession:
    """One FMU instance in one worker thread, reset between runs."""

    def __init__(self, unzipdir, plan):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
        from fmpy import calloc, free
        from fmpy.logging import addLoggerProxy

        md = read_model_description(unzipdir)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.plan = plan
        self.messages = []
        # The logger and its callbacks live as long as the instance (fmpy's native proxy
        # keeps a pointer to the last logger installed).
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self.callbacks))
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"sweep-{threading.get_ident()}")
        self.fmu.instantiate(callbacks=self.callbacks)
        # Runs started on this instance: every one after the first begins with fmi2Reset.
        self.runs = 0

    def _log(self, env, name, status, category, message):
        self.messages.append(message.decode(errors="replace"))
        del self.messages[:-20]

    def _set_reals(self, values):
        if values:
            names = list(values)
            self.fmu.setReal([self.vr[n] for n in names], [float(values[n]) for n in names])

    def run(self, point, law):
        """The metric columns of one run, or the reason it failed."""
        from fmpy.fmi1 import FMICallException

        plan = self.plan
        sources = plan["metric_sets"][point["metric_set"]]
        self.messages.clear()
        try:
            if self.runs:
                self.fmu.reset()
            self.runs += 1
            self.fmu.setupExperiment(startTime=0.0, stopTime=point["stop_time"])
            self.fmu.enterInitializationMode()
            self._set_reals({**plan["base_reals"], **point["reals"]})
            ints = {plan["law_variable"]: law["code"], **point["integers"]}
            self.fmu.setInteger([self.vr[n] for n in ints], [int(v) for v in ints.values()])
            self._set_reals(point["inputs"])
            self.fmu.exitInitializationMode()
            outputs = sorted({s["output"] for s in sources})
            refs = [self.vr[o] for o in outputs]
            readings = {}
            t = 0.0
            for at in point["read_at"]:
                if at > t:
                    self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=at - t)
                    t = at
                readings[at] = dict(zip(outputs, self.fmu.getReal(refs)))
            end = point["read_at"][-1]
            values = {}
            for s in sources:
                reading = readings[end if s["at"] is None else s["at"]]
                values[s["column"]] = reading[s["output"]] * s["scale"]
            if not all(np.isfinite(list(values.values()))):
                return None, "metrics are not finite"
            return values, None
        except FMICallException as e:
            errors = [m for m in self.messages if m]
            return None, f"{plan['case']}/{law['name']}: {errors[-1] if errors else e}"

    def close(self):
        try:
            self.fmu.terminate()
        except Exception:
            pass
        self.fmu.freeInstance()


try:
    from distributed.diagnostics.plugin import WorkerPlugin
except ImportError:  # the module must import without Dask to show its help
    WorkerPlugin = object


class FmuPlugin(WorkerPlugin):
    """Carries the FMU and the plan's shared part to each worker, extracts the FMU once and
    gives each worker thread its own instance."""

    name = PLUGIN_NAME

    def __init__(self, fmu_bytes, plan):
        self.fmu_bytes = fmu_bytes
        self.plan = plan

    def setup(self, worker):
        from fmpy import extract

        self.directory = tempfile.mkdtemp(prefix="fbrms-dask-")
        archive = pathlib.Path(self.directory, "FBRMS.fmu")
        archive.write_bytes(self.fmu_bytes)
        self.unzipdir = extract(str(archive), unzipdir=str(pathlib.Path(self.directory, "fmu")))
        self.local = threading.local()
        self.sessions = []
        self.lock = threading.Lock()

    def session(self):
        session = getattr(self.local, "session", None)
        if session is None:
            session = FmuSession(self.unzipdir, self.plan)
            self.local.session = session
            with self.lock:
                self.sessions.append(session)
        return session

    def teardown(self, worker):
        for session in self.sessions:
            session.close()
        shutil.rmtree(self.directory, ignore_errors=True)


def run_chunk(runs):
    """Runs of (point, law) in one worker, one after the other on its FMU instance: their
    results, the worker, and its memory and run count after the chunk."""
    import psutil
    from distributed import get_worker

    worker = get_worker()
    session = worker.plugins[PLUGIN_NAME].session()
    process = psutil.Process()
    results, rss = [], []
    for point, law in runs:
        results.append((point["point"], law["name"], *session.run(point, law)))
        rss.append([session.runs, process.memory_info().rss])
    return {"results": results, "worker": worker.address, "rss": rss}


def chunks(runs, workers, size=None):
    """The runs cut into tasks: about 8 per worker (Dask keeps a few kilobytes of
    bookkeeping per task, and a run of a short sweep takes a millisecond), at most 32 runs
    each so that the workers stay balanced."""
    size = size or max(1, min(32, len(runs) // (8 * max(1, workers))))
    return [runs[i : i + size] for i in range(0, len(runs), size)]


def row_fields(plan, point, law, values=None, error=None):
    metrics = plan["columns"][2 + len(plan["paths"]) : -2]
    fields = [str(point["point"]), law["name"], *point["values"]]
    if error is None:
        fields += [number(values[c]) if c in values else "" for c in metrics] + ["ok", ""]
    else:
        fields += ["" for _ in metrics] + ["error", error]
    return fields


def main():
    parser = argparse.ArgumentParser(description="Run an fbrms sweep SPEC on a Dask cluster with the closed-loop FMU under fmpy.")
    parser.add_argument("spec", help="the sweep's SPEC (JSON), as for `fbrms sweep`")
    parser.add_argument("--out", default="out/sweep-dask", help="output directory")
    parser.add_argument("--scheduler", help="address of a running Dask scheduler (default: a LocalCluster)")
    parser.add_argument("--workers", type=int, help="LocalCluster worker processes (default: all cores)")
    parser.add_argument("--fbrms", help="the fbrms binary that plans the sweep and builds the FMU")
    parser.add_argument("--profile", action="store_true", help="keep Dask's statistical profiler on in the LocalCluster's workers (off by default: it grows a worker's memory for an hour)")
    parser.add_argument("--chunk", type=int, help="runs per Dask task (default: about 8 tasks per worker, at most 32 runs each)")
    args = parser.parse_args()

    import dask
    from distributed import Client, LocalCluster, as_completed

    started = time.time()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    planned = subprocess.run([find_fbrms(args.fbrms), "sweep", args.spec, "--out", str(out), "--fmu-plan"], capture_output=True, text=True)
    if planned.returncode != 0:
        sys.exit(f"sweep_dask.py: {planned.stderr.strip() or planned.stdout.strip()}")
    plan = json.loads((out / "fmu_plan.json").read_text())
    fmu_bytes = (out / plan["fmu"]).read_bytes()
    shared = {k: plan[k] for k in ["case", "law_variable", "base_reals", "metric_sets"]}

    cluster = None
    if not args.profile:
        # Dask's statistical profiler samples every worker thread's stack and keeps an hour
        # of history: tens of KiB per second of runs, all of it in ctypes calls into the FMU.
        # The workers of a LocalCluster inherit this configuration.
        dask.config.set({"distributed.worker.profile.enabled": False})
    if args.scheduler:
        client = Client(args.scheduler)
    else:
        cluster = LocalCluster(n_workers=args.workers or os.cpu_count() or 1, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
        client.wait_for_workers(len(cluster.workers))
    try:
        client.register_plugin(FmuPlugin(fmu_bytes, shared), name=PLUGIN_NAME)
        rows = {}
        runs = []
        for point in plan["points"]:
            for law in plan["laws"]:
                if "error" in point:
                    rows[(point["point"], law["name"])] = row_fields(plan, point, law, error=point["error"])
                else:
                    runs.append((point, law))
        # Only the as_completed iterator holds the futures, and each is released once its rows
        # are taken: a worker keeps a result for as long as the client refers to it.
        pending = as_completed()
        for chunk in chunks(runs, len(client.scheduler_info()["workers"]) or 1, args.chunk):
            pending.add(client.submit(run_chunk, chunk, pure=False))
        points = {p["point"]: p for p in plan["points"]}
        laws = {l["name"]: l for l in plan["laws"]}
        memory = {}
        for future in pending:
            r = future.result()
            future.release()
            for point, law, values, error in r["results"]:
                rows[(point, law)] = row_fields(plan, points[point], laws[law], values, error)
            m = memory.setdefault(r["worker"], {"runs": 0, "rss_samples": []})
            m["runs"] += len(r["results"])
            m["rss_samples"].extend(r["rss"])
        workers = len(client.scheduler_info()["workers"])
    finally:
        client.close()
        if cluster is not None:
            cluster.close()

    law_order = [l["name"] for l in plan["laws"]]
    ordered = sorted(rows.items(), key=lambda kv: (kv[0][0], law_order.index(kv[0][1])))
    text = csv_line(plan["columns"]) + "\n" + "".join(csv_line(fields) + "\n" for _, fields in ordered)
    (out / "sweep.csv").write_text(text)
    failed = sum(1 for _, fields in ordered if fields[-2] != "ok")
    for m in memory.values():
        # [runs done by the worker's instance, resident bytes] after each run.
        m["rss_samples"].sort()
        m["rss_first_bytes"], m["rss_last_bytes"] = m["rss_samples"][0][1], m["rss_samples"][-1][1]
        m["rss_max_bytes"] = max(b for _, b in m["rss_samples"])
    wall = time.time() - started
    summary = {
        "spec": plan["spec"],
        "versions": {**plan["versions"], "fmpy": __import__("fmpy").__version__, "dask": __import__("dask").__version__, "distributed": __import__("distributed").__version__},
        "runner": "examples/python/sweep_dask.py",
        "scheduler": args.scheduler or "LocalCluster",
        "workers": workers,
        "columns": plan["columns"],
        "status": "complete",
        "runs": len(ordered),
        "failed_runs": failed,
        "timing": {"wall_s": wall},
        "memory_per_worker": memory,
    }
    (out / "sweep.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"{len(ordered)} runs, {failed} failed, in {wall:.2f} s on {workers} Dask workers; wrote {out / 'sweep.csv'} and {out / 'sweep.json'}")


if __name__ == "__main__":
    main()
