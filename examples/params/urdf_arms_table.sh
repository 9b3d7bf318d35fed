#!/bin/sh
# The README's table of the five laws on the two URDF arms (examples/params/panda.json,
# ur5.json), from the fbrms CLI's own output: `fbrms paper` for the 100 s run (its
# metrics.json: tracking error, peak base deflection, E_b at the end, peak torques) and
# `fbrms simulate --duration 40` per law for the base energy integral over the task itself
# (the same deterministic run stopped at the figure-eight's end).
#
#   cargo build --release && sh examples/params/urdf_arms_table.sh [OUT]
set -eu
here=$(cd "$(dirname "$0")" && pwd)
fbrms=${FBRMS:-$here/../../target/release/fbrms}
out=${1:-out/urdf_arms}
mkdir -p "$out"
out=$(cd "$out" && pwd)
cd "$here"
for arm in panda ur5; do
    mkdir -p "$out/$arm"
    "$fbrms" paper --params $arm.json --out "$out/$arm" > "$out/$arm/paper.txt" 2> "$out/$arm/paper.err"
    for law in none mbdf bedp lqr coupled; do
        "$fbrms" simulate --law $law --params $arm.json --duration 40 --out "$out/$arm/task_$law" > /dev/null 2>&1
    done
done
python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
labels = {"none": "NONE", "mbdf": "MBDF", "bedp": "BEDP", "lqr": "LQR", "coupled": "COUPLED"}
print("| arm | law | RMS err mm | max err mm | peak base transl mm | peak base rot mrad | int E_b 0-40 s J s | E_b(100 s) J | peak abs(tau) N m |")
print("|---|---|---|---|---|---|---|---|---|")
for arm, name in [("panda", "Franka panda (7)"), ("ur5", "UR5 (6)")]:
    full = json.load(open(f"{out}/{arm}/metrics.json"))
    for law, label in labels.items():
        m = full[law]
        task = json.load(open(f"{out}/{arm}/task_{law}/metrics.json"))[law]
        torques = " / ".join(f"{t:.3g}" for t in m["peak_torque_Nm"])
        print(f"| {name} | {label} | {m['rms_error_mm']:.4g} | {m['max_error_mm']:.4g} | {m['peak_base_translation_mm']:.4g} | "
              f"{m['peak_base_rotation_mrad']:.4g} | {task['base_energy_integral_Js']:.4g} | {m['base_energy_100s_J']:.4g} | {torques} |")
PY
