"""The sphere-cloud benchmark: snare against LIGGGHTS on the identical problem.

Simple cubic lattice, spacing 0.29 m, radius 0.15 m (neighbours overlap by 0.01 m), mass
0.1 kg, linear normal spring k = 1e6 N/m, no damping, no friction, no gravity, velocity Verlet,
dt = 1e-5 s, 1,000 steps; the velocity of particle id = 1 + i + nx (j + ny k) is
(2 sin(12.9898 id), 2 sin(78.233 id), 2 sin(37.719 id)) m/s.

snare reads the cloud as a CSV file (`cloud: csv(path)`); LIGGGHTS (Debian's `liggghts`,
`pair_style gran model hooke/stiffness`, no tangential force, `neighbor 0.05 bin`) reads the
same particles as a data file. Both run here, one after the other, on 1 and 2 threads
(snare: RAYON_NUM_THREADS) or MPI ranks (LIGGGHTS); the loop time is each code's own (snare:
`wall_time_s` of the run, LIGGGHTS: "Loop time"), so start-up is excluded for both. Each pair
of runs is repeated (interleaved, so both codes see the same minutes of a shared machine) and
the table gives the best and the median time of each code and the ratios of both: on a
virtual machine one run of a 196-sphere problem varies by 2× (see docs/performance.md). The
final kinetic energies are compared, and the peak memory of each code's one-thread (one-rank)
run, with what a particle adds to it between the two largest lattices run (`benches/peak.py`).

usage: python3 benches/compare/dem_vs_liggghts.py [--repeat K] [SIZES...]   (e.g. 7x7x4 10x10x10; K = 5)
Needs: a release build of snare (cargo build --release), `apt-get install liggghts`.
"""

import json
import math
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benches"))
import peak  # noqa: E402
SNARE = ROOT / "target" / "release" / "snare"
SPACING, RADIUS, MASS, K, DT, STEPS = 0.29, 0.15, 0.1, 1e6, 1e-5, 1000


def particles(nx, ny, nz):
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                pid = 1 + i + nx * (j + ny * k)
                v = (2 * math.sin(12.9898 * pid), 2 * math.sin(78.233 * pid), 2 * math.sin(37.719 * pid))
                yield pid, (i * SPACING, j * SPACING, k * SPACING), v


def run_snare(nx, ny, nz, work, threads):
    cloud = work / "cloud.csv"
    with open(cloud, "w") as f:
        f.write("id,x,y,z,vx,vy,vz,radius,mass\n")
        for pid, x, v in particles(nx, ny, nz):
            f.write(f"{pid},{x[0]!r},{x[1]!r},{x[2]!r},{v[0]!r},{v[1]!r},{v[2]!r},{RADIUS},{MASS}\n")
    scene = work / "dem.ron"
    scene.write_text(
        f"""Scene(
    name: "dem_lattice_{nx}x{ny}x{nz}",
    debris: Some(DebrisSpec(cloud: csv(path: "cloud.csv"))),
    contact: ContactSpec(penalty: {K:e}, margin: 0.05),
    solver: dynamic(DynamicSolver(integrator: velocity_verlet, dt: {DT:e}, duration: {DT * STEPS:e}, output_every: {STEPS})),
)
"""
    )
    out = work / f"snare_out_{threads}"
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    rss = peak.run([str(SNARE), "run", str(scene), "--out", str(out), "--quiet"],
                   env=env, stdout=subprocess.DEVNULL)
    s = json.loads((out / "summary.json").read_text())
    return s["wall_time_s"], s["kinetic_energy_j"], rss


def run_liggghts(nx, ny, nz, work, ranks):
    data = work / "data.lmp"
    n = nx * ny * nz
    density = MASS / (4.0 / 3.0 * math.pi * RADIUS**3)
    pad = 1.0
    hi = [(m - 1) * SPACING for m in (nx, ny, nz)]
    with open(data, "w") as f:
        f.write(f"snare DEM benchmark lattice\n\n{n} atoms\n1 atom types\n\n")
        for lo_, hi_, ax in zip((0, 0, 0), hi, "xyz"):
            f.write(f"{lo_ - pad} {hi_ + pad} {ax}lo {ax}hi\n")
        f.write("\nAtoms\n\n")
        vel = []
        for pid, x, v in particles(nx, ny, nz):
            f.write(f"{pid} 1 {2 * RADIUS!r} {density!r} {x[0]!r} {x[1]!r} {x[2]!r}\n")
            vel.append(f"{pid} {v[0]!r} {v[1]!r} {v[2]!r} 0 0 0\n")
        f.write("\nVelocities\n\n")
        f.writelines(vel)
    script = work / "in.dem"
    script.write_text(
        f"""atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
read_data {data}
neighbor 0.05 bin
neigh_modify delay 0
pair_style gran model hooke/stiffness tangential no_history tangential_damping off limitForce off
pair_coeff * *
fix m1 all property/global kn peratomtypepair 1 {K:e}
fix m2 all property/global kt peratomtypepair 1 0.0
fix m3 all property/global gamman peratomtypepair 1 0.0
fix m4 all property/global gammat peratomtypepair 1 0.0
fix m5 all property/global coefficientFriction peratomtypepair 1 0.0
timestep {DT:e}
fix integr all nve/sphere
thermo_style custom step atoms ke
thermo_modify norm no lost ignore
thermo_modify format float %.15g
thermo {STEPS}
run {STEPS}
"""
    )
    cmd = ["liggghts", "-in", str(script), "-log", str(work / f"log.{ranks}")]
    if ranks > 1:
        cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(ranks)] + cmd
    env = dict(os.environ, OMP_NUM_THREADS="1")
    log = work / f"stdout.{ranks}"
    with open(log, "w") as f:
        try:
            rss = peak.run(cmd, cwd=work, stdout=f, stderr=subprocess.STDOUT, env=env)
        except subprocess.CalledProcessError:
            raise SystemExit(f"liggghts failed:\n{log.read_text()[-3000:]}")
    text = log.read_text()
    loop = float(re.search(r"Loop time of ([0-9.eE+-]+)", text).group(1))
    rows = re.findall(rf"^\s*{STEPS}\s+{n}\s+([0-9.eE+-]+)", text, re.M)
    return loop, float(rows[-1]), rss


def main():
    args = sys.argv[1:]
    repeat = 5
    if args[:1] == ["--repeat"]:
        repeat, args = int(args[1]), args[2:]
    sizes = args or ["7x7x4", "10x10x10", "25x20x20", "50x50x40"]
    print(f"best and median of {repeat} interleaved runs each")
    print("| lattice | particles | threads | snare loop, best / median [s] | LIGGGHTS loop, best / median [s] | "
          "snare Mpart-steps/s (best) | ratio of best | ratio of medians | KE snare [J] | KE LIGGGHTS [J] | rel. diff | "
          "peak memory snare / LIGGGHTS [MB] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    memory = []
    for size in sizes:
        nx, ny, nz = (int(v) for v in size.split("x"))
        n = nx * ny * nz
        with tempfile.TemporaryDirectory() as tmp:
            work = Path(tmp)
            times = {(code, threads): [] for code in ("snare", "liggghts") for threads in (1, 2)}
            rss = {}
            for _ in range(repeat):
                for threads in (1, 2):
                    ts, ke_s, rss["snare", threads] = run_snare(nx, ny, nz, work, threads)
                    tl, ke_l, rss["liggghts", threads] = run_liggghts(nx, ny, nz, work, threads)
                    times["snare", threads].append(ts)
                    times["liggghts", threads].append(tl)
            memory.append((n, rss["snare", 1], rss["liggghts", 1]))
            for threads in (1, 2):
                s, l = sorted(times["snare", threads]), sorted(times["liggghts", threads])
                med = lambda t: t[len(t) // 2]
                print(f"| {size} | {n} | {threads} | {s[0]:.4f} / {med(s):.4f} | {l[0]:.4f} / {med(l):.4f} | "
                      f"{n * STEPS / s[0] / 1e6:.2f} | {l[0] / s[0]:.2f} | {med(l) / med(s):.2f} | "
                      f"{ke_s:.10g} | {ke_l:.10g} | {abs(ke_s - ke_l) / ke_l:.1e} | "
                      f"{rss['snare', threads] / 1e6:.1f} / {rss['liggghts', threads] / 1e6:.1f} |", flush=True)
    if len(memory) > 1:
        (n0, s0, l0), (n1, s1, l1) = memory[-2:]
        print(f"peak memory per particle (one thread / one rank, between {n0} and {n1} particles): "
              f"snare {peak.per_item((n0, s0), (n1, s1)):.0f} B, LIGGGHTS {peak.per_item((n0, l0), (n1, l1)):.0f} B")


main()
