"""Simulates FBRMS.fmu with fmpy for the four null-space laws over the scenario's 100 s
and plots the base energy of each (the paper's Fig. 6) into a PNG.

    tests/python/run.sh            # once: builds out/fmu/FBRMS.fmu and the .venv
    .venv/bin/python examples/python/plot_base_energy.py [FMU] [PNG]
"""

import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from fmpy import simulate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[2]
LAWS = ["none", "mbdf", "bedp", "lqr"]


def main():
    fmu = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "out" / "fmu" / "FBRMS.fmu")
    png = pathlib.Path(sys.argv[2] if len(sys.argv) > 2 else ROOT / "out" / "fmu" / "base_energy.png")
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for code, law in enumerate(LAWS):
        result = simulate_fmu(fmu, stop_time=100.0, step_size=1e-3, output_interval=1e-2, start_values={"controller": code}, output=["base_energy", "base_energy_integral"], timeout=600)
        ax.plot(result["time"], result["base_energy"], label=f"{law} (integral {result['base_energy_integral'][-1]:.3g} J s)")
        print(f"{law:5s} base energy at 100 s {result['base_energy'][-1]:.4g} J, integral {result['base_energy_integral'][-1]:.4g} J s")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("base energy E_b (J)")
    ax.set_yscale("log")
    ax.set_ylim(1e-4, None)
    ax.set_title("FBRMS FMU: base energy per null-space law")
    ax.axvline(40.0, color="grey", lw=0.5)
    ax.legend()
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=120)
    print(f"wrote {png}")


if __name__ == "__main__":
    main()
