"""Scale study (the scaling benchmark): the paper's 4 m net with a 0.1 m mesh (3,280 elements)
shot into a lattice of 1e3, 1e4 and 1e5 small spheres just ahead of it, velocity Verlet with
the lumped mass, 1e-6 s steps; steps per second over the first 2 ms (the net reaches the first
layer after ~0.5 ms), the stage times, and the exponent of the cost against N fitted over the
three sizes, and the peak memory of each run with what a sphere adds to it (the difference
between the two largest clouds, so the net and the fixed costs cancel).

usage: python3 benches/scale_study.py [STEPS]     (RAYON_NUM_THREADS sets the threads)
Needs: a release build of snare (cargo build --release).
"""

import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import peak

ROOT = Path(__file__).resolve().parents[1]
SNARE = ROOT / "target" / "release" / "snare"
STEPS = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
DT = 1e-6

# (rows, columns, layers, spacing): about 1e3, 1e4 and 1e5 spheres of radius 0.015 m.
CLOUDS = [(32, 32, 1, 0.125), (100, 100, 1, 0.04), (100, 100, 10, 0.04)]


def scene(rows, columns, layers, spacing):
    return f"""Scene(
    name: "scale_{rows * columns * layers}",
    thread: ThreadModel(section: circular(young: 131e9, diameter: 0.001, density: 1440.0), axial: slack, bending: paper),
    net: Some(NetSpec(size: (4.0, 4.0), mesh: 0.1, elements_per_cell: 1, travel: (0.0, 0.0, 1.0),
                      bullets: Some(NetBullets(mass: 0.6, speed: 21.0, angle_deg: 0.0)))),
    debris: Some(DebrisSpec(
        cloud: lattice(layers: {layers}, rows: {rows}, columns: {columns}, spacing: {spacing}, layer_spacing: {spacing}, distance: 0.03),
        radius: 0.015, mass: 0.001)),
    contact: ContactSpec(penalty: 1e4, margin: 0.01),
    solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: {DT:e}, duration: {DT * STEPS:e}, output_every: {STEPS}, mass: lumped)),
)
"""


def main():
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for cloud in CLOUDS:
            path = Path(tmp) / "scale.ron"
            path.write_text(scene(*cloud))
            out = Path(tmp) / "out"
            rss = peak.run([str(SNARE), "run", str(path), "--out", str(out), "--quiet"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            s = json.loads((out / "summary.json").read_text())
            n = cloud[0] * cloud[1] * cloud[2]
            rows.append((n, s, rss))
    print("| spheres | elements | DOFs | steps/s | contact [s] | element forces [s] | solve [s] | wall [s] | peak memory [MB] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for n, s, rss in rows:
        st = dict(s["stage_time_s"])
        print(f"| {n} | {s['elements']} | {s['dofs']} | {s['steps'] / s['wall_time_s']:.0f} | {st.get('contact', 0):.2f} | "
              f"{st.get('element_forces', 0):.2f} | {st.get('solve', 0):.2f} | {s['wall_time_s']:.2f} | {rss / 1e6:.1f} |")
    (n0, _, b0), (n1, _, b1) = rows[-2:]
    print(f"peak memory per sphere: {peak.per_item((n0, b0), (n1, b1)):.0f} B (between {n0} and {n1} spheres)")
    # Exponent of the cost per step against N (least squares on the logs).
    xs = [math.log(n) for n, _, _ in rows]
    ys = [math.log(s["wall_time_s"] / s["steps"]) for _, s, _ in rows]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
    contact = [math.log(dict(s["stage_time_s"]).get("contact", 1e-12) / s["steps"]) for _, s, _ in rows]
    mc = sum(contact) / len(contact)
    slope_c = sum((x - mx) * (y - mc) for x, y in zip(xs, contact)) / sum((x - mx) ** 2 for x in xs)
    print(f"cost per step ~ N^{slope:.2f} (whole step), contact stage ~ N^{slope_c:.2f}")


main()
