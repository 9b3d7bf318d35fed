"""Times fmpy's whole 100 s LQR run of FBRMS.fmu at 1 ms communication steps beside the
native run of the same scenario (the CLI's `simulate`, a separate process, timed whole).

    .venv/bin/python examples/python/time_fmpy.py [FMU]
"""

import os
import pathlib
import subprocess
import sys
import tempfile
import time

from fmpy import simulate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[2]


def best_of(n, run):
    times = []
    for _ in range(n):
        t = time.perf_counter()
        run()
        times.append(time.perf_counter() - t)
    return min(times)


def main():
    fmu = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "out" / "fmu" / "FBRMS.fmu")
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    exe = target / "release" / "fbrms"
    if not exe.is_file():
        sys.exit(f"{exe} not found: build it with cargo build --release")
    # fmpy records every output each step unless told otherwise: time it both ways.
    record_one = lambda: simulate_fmu(fmu, stop_time=100.0, step_size=1e-3, output_interval=1e-3, start_values={"controller": 3}, output=["base_energy"], timeout=600)
    record_all = lambda: simulate_fmu(fmu, stop_time=100.0, step_size=1e-3, output_interval=1e-3, start_values={"controller": 3}, timeout=600)
    with tempfile.TemporaryDirectory() as out:
        native = lambda: subprocess.run([str(exe), "simulate", "--law", "lqr", "--out", out], check=True, stdout=subprocess.DEVNULL)
        t_native = best_of(3, native)
    t_one = best_of(3, record_one)
    t_all = best_of(2, record_all)
    print(f"native `fbrms simulate --law lqr` (100 s, whole process, CSV at 10 ms): {t_native:.3f} s")
    print(f"fmpy simulate_fmu, 100000 steps of 1 ms, recording 1 output:          {t_one:.3f} s ({t_one / t_native:.1f}x)")
    print(f"fmpy simulate_fmu, 100000 steps of 1 ms, recording all outputs:       {t_all:.3f} s ({t_all / t_native:.1f}x)")


if __name__ == "__main__":
    main()
