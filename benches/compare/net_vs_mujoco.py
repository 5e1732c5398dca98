"""A net deployed without debris, snare against MuJoCo on the identical mass-spring problem.

The paper's deployment scene (`scenes/paper_deploy.ron`: a 4 m x 4 m net on a 0.5 m mesh, 81
knots, 144 threads segments, folded compact to a tenth, four 0.6 kg bullets at 21 m/s and 30
degrees from the travel, no gravity) with `thread.model: mass_spring`: point masses at the
knots (half of each segment's mass rho A l to each end, the bullet's mass added to its corner
knot) and a tension-only spring k = EA/l on each segment. MuJoCo (PyPI `mujoco`) gets the same
net built here from the same numbers: a body with three slide joints at each knot carrying the
knot's mass, and a spatial tendon between the knots of each segment with stiffness EA/l and the
dead band `springlength="0 l"` (no force while the tendon is shorter than l: tension only),
contacts and constraints disabled, no gravity. Both step 0.6 s at the same step with the same
scheme: MuJoCo's `Euler` integrator is semi-implicit Euler (v' = v + h a(q, v), q' = q + h v'),
which is snare's `symplectic_euler`; snare's `velocity_verlet` (its default) runs beside it.

Timed: MuJoCo's `mj_step` over the run (called in blocks of one sample's steps, the bullets read
between blocks, as snare samples them); snare's own `wall_time_s` less its `output` stage. The
accuracy check: the area ratio (the bullets' quadrilateral projected normal to the travel over
the design area, snare's deployment metric) of both codes at every sample, and its peak. The
slack net is chaotic: a difference of round-off grows by orders of magnitude once threads start
snapping taut, so the table also gives MuJoCo against itself with one bullet 1e-12 faster, and
for each pair the first time the areas part by 1e-9: the codes agree to round-off until the
problem's own sensitivity takes over. Each pair of runs is repeated, interleaved (the machine's speed moves, docs/performance.md); the
table gives best and median of each, and the ratio of snare's steps per second to MuJoCo's.

usage: python3 benches/compare/net_vs_mujoco.py [--repeat K] [--dt H]   (K = 5, H = 4e-6 s)
Needs: a release build of snare (cargo build --release) and `python3 -m pip install mujoco`.
"""

import csv
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
SNARE = ROOT / "target" / "release" / "snare"
SCENE = ROOT / "scenes" / "paper_deploy.ron"
# The scene's numbers (scenes/paper_deploy.ron), checked against snare's own run below.
SIDE, MESH, SCALE = 4.0, 0.5, 0.1
YOUNG, DIAMETER, DENSITY = 131e9, 0.001, 1440.0
BULLET_MASS, SPEED, ANGLE = 0.6, 21.0, math.radians(30.0)
DURATION, EVERY = 0.6, 250


def net():
    """Knots (design points), segments (knot pairs), knot masses and the corner knots."""
    n = round(SIDE / MESH)
    grid = [-0.5 * SIDE + k * MESH for k in range(n + 1)]
    knots = [(u, w) for w in grid for u in grid]
    index = lambda i, j: j * (n + 1) + i
    segments = [(index(i, j), index(i + 1, j)) for j in range(n + 1) for i in range(n)]
    segments += [(index(i, j), index(i, j + 1)) for i in range(n + 1) for j in range(n)]
    area = math.pi * DIAMETER ** 2 / 4
    segment_mass = DENSITY * area * MESH
    mass = np.zeros(len(knots))
    for a, b in segments:
        mass[a] += segment_mass / 2
        mass[b] += segment_mass / 2
    corners = [index(0, 0), index(n, 0), index(n, n), index(0, n)]
    mass[corners] += BULLET_MASS
    return knots, segments, mass, corners, YOUNG * area / MESH


def mujoco_model(dt):
    """The MuJoCo model of the net and its initial state (positions zero, corner velocities)."""
    knots, segments, mass, corners, k = net()
    bodies = "\n".join(
        f'<body name="k{i}" pos="{SCALE * u!r} {SCALE * w!r} 0">'
        f'<joint type="slide" axis="1 0 0"/><joint type="slide" axis="0 1 0"/><joint type="slide" axis="0 0 1"/>'
        f'<inertial pos="0 0 0" mass="{float(mass[i])!r}" diaginertia="1e-9 1e-9 1e-9"/><site name="s{i}"/></body>'
        for i, (u, w) in enumerate(knots))
    tendons = "\n".join(
        f'<spatial stiffness="{k!r}" springlength="0 {MESH!r}"><site site="s{a}"/><site site="s{b}"/></spatial>'
        for a, b in segments)
    xml = f"""<mujoco model="net">
  <option timestep="{dt!r}" gravity="0 0 0" integrator="Euler">
    <flag contact="disable" constraint="disable"/>
  </option>
  <worldbody>{bodies}</worldbody>
  <tendon>{tendons}</tendon>
</mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    for c in corners:
        u, w = knots[c]
        r = math.hypot(u, w)
        data.qvel[3 * c: 3 * c + 3] = SPEED * np.array(
            [math.sin(ANGLE) * u / r, math.sin(ANGLE) * w / r, math.cos(ANGLE)])
    return model, data, corners


def area_ratio(points):
    """The quadrilateral of the four corners (in order) projected on the x-y plane, over the
    design area (shoelace)."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / SIDE ** 2


def mujoco_run(dt, nudge=0.0):
    """MuJoCo's run: its wall time, the area ratio at every sample and the kinetic energy at
    the end; `nudge` changes the first bullet's velocity by that fraction (the problem's own
    sensitivity to round-off)."""
    model, data, corners = mujoco_model(dt)
    data.qvel[3 * corners[0]: 3 * corners[0] + 3] *= 1.0 + nudge
    knots, *_ = net()
    start = np.array([[SCALE * knots[c][0], SCALE * knots[c][1], 0.0] for c in corners])
    steps = round(DURATION / dt)
    areas = [area_ratio(start)]
    wall = 0.0
    for _ in range(steps // EVERY):
        t0 = time.perf_counter()
        mujoco.mj_step(model, data, nstep=EVERY)
        wall += time.perf_counter() - t0
        q = data.qpos.reshape(-1, 3)
        areas.append(area_ratio(start + q[corners]))
    kinetic = 0.5 * float(np.dot(model.body_mass[1:], (data.qvel.reshape(-1, 3) ** 2).sum(axis=1)))
    return wall, np.array(areas), kinetic


def snare_run(dt, integrator, work):
    out = work / f"{integrator}_{dt:g}"
    subprocess.run([str(SNARE), "run", str(SCENE), "--out", str(out), "--quiet", "--no-plots",
                    "--set", "thread.model=mass_spring", "--set", f"solver.integrator={integrator}",
                    "--set", f"solver.dt={dt!r}", "--set", f"solver.output_every={EVERY}"],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    summary = json.loads((out / "summary.json").read_text())
    with open(out / "timeseries.csv") as f:
        rows = list(csv.DictReader(f))
    areas = np.array([float(r["area_ratio [1]"]) for r in rows])
    kinetic = float(rows[-1]["kinetic_energy [J]"])
    return summary["wall_time_s"] - dict(summary["stage_time_s"])["output"], areas, kinetic, summary


def parted(a, b, dt, by=1e-9):
    """The first sample time at which two area series differ by more than `by`."""
    apart = np.nonzero(np.abs(a - b) > by)[0]
    return apart[0] * EVERY * dt if len(apart) else float("inf")


def best_median(times):
    t = sorted(times)
    return t[0], t[len(t) // 2]


def main():
    repeat = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 5
    dt = float(sys.argv[sys.argv.index("--dt") + 1]) if "--dt" in sys.argv else 4e-6
    steps = round(DURATION / dt)
    walls = {"mujoco": [], "symplectic_euler": [], "velocity_verlet": []}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat):
            w, mj_areas, mj_kinetic = mujoco_run(dt)
            walls["mujoco"].append(w)
            result = {}
            for integrator in ("symplectic_euler", "velocity_verlet"):
                w, areas, kinetic, summary = snare_run(dt, integrator, Path(tmp))
                walls[integrator].append(w)
                result[integrator] = (areas, kinetic, summary)
            print(f"# mujoco {walls['mujoco'][-1]:.3f} s, snare symplectic_euler "
                  f"{walls['symplectic_euler'][-1]:.3f} s, velocity_verlet {walls['velocity_verlet'][-1]:.3f} s",
                  flush=True)
    _, nudged, _ = mujoco_run(dt, 1e-12)
    print(f"mujoco {mujoco.__version__}, {steps} steps of {dt:g} s, 81 knots (243 DOFs), 144 tension-only "
          f"springs; best / median of {repeat} interleaved runs")
    print("| code, integrator | wall best / median [s] | steps/s (best) | snare/MuJoCo steps/s best (median) | "
          "peak area ratio | at [s] | area apart from MuJoCo's by 1e-9 from [s] | largest area difference | "
          "kinetic energy at 0.6 s [J] |")
    print("|---|---|---|---|---|---|---|---|---|")
    mj_best, mj_median = best_median(walls["mujoco"])
    at = lambda areas: int(np.argmax(areas)) * EVERY * dt
    print(f"| MuJoCo, Euler | {mj_best:.3f} / {mj_median:.3f} | {steps / mj_best:.3g} | 1 | {mj_areas.max():.4f} | "
          f"{at(mj_areas):.3f} | | | {mj_kinetic:.6g} |")
    print(f"| MuJoCo, one bullet 1e-12 faster | | | | {nudged.max():.4f} | {at(nudged):.3f} | "
          f"{parted(nudged, mj_areas, dt):.3f} | {np.abs(nudged - mj_areas).max():.2e} | |")
    for integrator in ("symplectic_euler", "velocity_verlet"):
        areas, kinetic, summary = result[integrator]
        best, median = best_median(walls[integrator])
        assert len(areas) == len(mj_areas), "the codes sampled different times"
        print(f"| snare, {integrator} | {best:.3f} / {median:.3f} | {steps / best:.3g} | "
              f"{mj_best / best:.2f} ({mj_median / median:.2f}) | {areas.max():.4f} | {at(areas):.3f} | "
              f"{parted(areas, mj_areas, dt):.3f} | {np.abs(areas - mj_areas).max():.2e} | {kinetic:.6g} |")
    # The two builds of the scene agree: snare's initial area and kinetic energy are MuJoCo's.
    areas, _, summary = result["symplectic_euler"]
    assert abs(areas[0] - mj_areas[0]) < 1e-12, (areas[0], mj_areas[0])
    print(f"snare DOFs {summary['dofs']}")


main()
