"""ANCF stepping, snare against Exudyn on Exudyn's own terms (the ANCF speed benchmark).

A cantilever L = 1 m, rho A = 1 kg/m, EI = 10 N m^2, EA = 1e5 N, clamped at x = 0, under
gravity 9.81 m/s^2 for 1 s from the straight rest state, generalized-alpha with
rho_inf = 0.9, steps h = 1e-3 and 1e-4 s, 8, 64 and 512 elements. Exudyn (PyPI `exudyn`) runs
its planar ANCF cable `ObjectANCFCable2D` (clamp: x, y and the y-slope of node 0 fixed) with
its default Newton and its sparse solver (EigenSparse); snare runs its 3D cable (`bending: exact`, clamp: node 0's position and
gradient fixed, gravity along -z) with its default modified Newton. Both report the wall time
of the time integration alone, in this process for Exudyn (`SolveDynamic`, told to write no
solution file) and snare's own `wall_time_s` less its `output` stage (the two frames written
during the run to read the tip from, each file made durable with `fsync`: 1.4-4.5 ms of an
8-element run's 8-11 ms), and the tip deflection at t = 1 s. The accuracy of a run is its tip's
distance from each code's own finest run (512 elements, h = 1e-4 s); a code's throughput is
element-steps per second. Each pair of runs is repeated, interleaved (both codes see the same
minutes of a shared machine, whose speed moves by up to 2x, docs/performance.md), and the
table gives each code's best and median time and the ratios of both. snare's peak memory per element (implicit: the Newton matrix and its
factor included) comes from the difference of its two largest meshes at each step
(`benches/peak.py`); Exudyn runs in this process, so its memory is not separated.

usage: python3 benches/compare/ancf_vs_exudyn.py [--quick] [--repeat K]   (--quick: 8 and 64 elements, h = 1e-3; K = 3)
Needs: a release build of snare (cargo build --release) and `python3 -m pip install exudyn`.
"""

import json
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import exudyn as exu
from exudyn.itemInterface import (
    CoordinateConstraint, LoadMassProportional, MarkerBodyMass, MarkerNodeCoordinate,
    NodePoint2DSlope1, NodePointGround, ObjectANCFCable2D,
)

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benches"))
import peak  # noqa: E402
sys.path.insert(0, str(ROOT / "benches" / "compare"))
import vtp  # noqa: E402
SNARE = ROOT / "target" / "release" / "snare"
L, RHO_A, EI, EA, G, RHO_INF, T = 1.0, 1.0, 10.0, 1e5, 9.81, 0.9, 1.0


def exudyn_run(n, h):
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    l = L / n
    nodes = [mbs.AddNode(NodePoint2DSlope1(referenceCoordinates=[i * l, 0, 1, 0])) for i in range(n + 1)]
    for i in range(n):
        o = mbs.AddObject(ObjectANCFCable2D(nodeNumbers=[nodes[i], nodes[i + 1]], physicsLength=l,
                                            physicsMassPerLength=RHO_A, physicsBendingStiffness=EI,
                                            physicsAxialStiffness=EA))
        m = mbs.AddMarker(MarkerBodyMass(bodyNumber=o))
        mbs.AddLoad(LoadMassProportional(markerNumber=m, loadVector=[0, -G, 0]))
    ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=mbs.AddNode(NodePointGround()), coordinate=0))
    for c in (0, 1, 3):
        mark = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=c))
        mbs.AddObject(CoordinateConstraint(markerNumbers=[ground, mark]))
    mbs.Assemble()
    s = exu.SimulationSettings()
    s.timeIntegration.numberOfSteps = int(round(T / h))
    s.timeIntegration.endTime = T
    s.timeIntegration.generalizedAlpha.spectralRadius = RHO_INF
    s.timeIntegration.verboseMode = 0
    s.solutionSettings.writeSolutionToFile = False
    # Exudyn's own advice above 1,000 unknowns; the dense default is slower at every size here.
    s.linearSolverType = exu.LinearSolverType.EigenSparse
    start = time.perf_counter()
    try:
        exu.SolveDynamic(mbs, s)
    except exu.SolverError:
        return float("nan"), (float("nan"), float("nan"))
    wall = time.perf_counter() - start
    tip = mbs.GetNodeOutput(nodes[-1], exu.OutputVariableType.Position)
    return wall, (tip[0], tip[1])


def snare_run(n, h, work):
    scene = work / f"cantilever_{n}_{h:g}.ron"
    scene.write_text(f"""Scene(
    name: "exudyn_cantilever",
    thread: ThreadModel(section: properties(ea: {EA:e}, ei: {EI:e}, rho_a: {RHO_A:e}), axial: full, bending: exact),
    threads: [ThreadSpec(start: (0.0, 0.0, 0.0), end: ({L:e}, 0.0, 0.0), elements: {n})],
    supports: [Support(at: NodeRef(thread: 0, node: 0), kind: clamped)],
    gravity: uniform(g: (0.0, 0.0, {-G:e})),
    solver: dynamic(DynamicSolver(integrator: generalized_alpha(rho_inf: {RHO_INF}), dt: {h:e}, duration: {T:e}, output_every: {int(round(T / h))})),
)
""")
    out = work / f"out_{n}_{h:g}"
    # The last frame's last polyline point is the tip (frames carry positions exactly).
    rss = peak.run([str(SNARE), "run", str(scene), "--out", str(out), "--quiet", "--frames-every", f"{T:e}",
                    "--frame-samples", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    summary = json.loads((out / "summary.json").read_text())
    frames = ET.parse(out / "frames.pvd").getroot().findall(".//DataSet")
    points = vtp.floats(out / frames[-1].get("file"))
    tip = points[3 * n: 3 * n + 3]
    summary["peak_memory_b"] = rss
    integration = summary["wall_time_s"] - dict(summary["stage_time_s"])["output"]
    return integration, (tip[0], tip[2]), summary


def best_median(times):
    """The best and the median of a list of run times (NaN when a run stopped)."""
    t = sorted(times)
    return t[0], t[len(t) // 2]


def main():
    quick = "--quick" in sys.argv
    repeat = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 3
    cases = [(n, h) for h in ((1e-3,) if quick else (1e-3, 1e-4)) for n in ((8, 64) if quick else (8, 64, 512))]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n, h in cases:
            we, ws = [], []
            for _ in range(repeat):
                w, te = exudyn_run(n, h)
                we.append(w)
                w, ts, summary = snare_run(n, h, Path(tmp))
                ws.append(w)
            rows.append((n, h, best_median(we), te, best_median(ws), ts, summary["newton_iterations"],
                         summary["newton_factorizations"], summary["peak_memory_b"]))
            print(f"# {n} elements, h = {h:g}: exudyn {we} s tip {te}, snare {ws} s tip {ts}", flush=True)
    # Each code's reference: its finest run that finished (Exudyn's solver may stop).
    finished = lambda tip: tip[0] == tip[0]
    ref_e = [r[3] for r in rows if finished(r[3])][-1]
    ref_s = [r[5] for r in rows if finished(r[5])][-1]
    dist = lambda a, b: ((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2) ** 0.5
    print(f"best and median of {repeat} interleaved runs each")
    print("| elements | h [s] | Exudyn best / median [s] | snare best / median [s] | Exudyn Mel-steps/s (best) | "
          "snare Mel-steps/s (best) | ratio of best | ratio of medians | Exudyn tip error [m] | snare tip error [m] | "
          "snare Newton its / factorizations |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for n, h, (we, wem), te, (ws, wsm), ts, its, fac, _ in rows:
        es = n * round(T / h) / 1e6
        print(f"| {n} | {h:g} | {we:.3f} / {wem:.3f} | {ws:.3f} / {wsm:.3f} | {es / we:.3f} | {es / ws:.3f} | "
              f"{we / ws:.2f} | {wem / wsm:.2f} | {dist(te, ref_e):.2e} | {dist(ts, ref_s):.2e} | {its} / {fac} |")
    for h in sorted({r[1] for r in rows}, reverse=True):
        (n0, b0), (n1, b1) = [(r[0], r[8]) for r in rows if r[1] == h][-2:]
        print(f"snare peak memory per element, h = {h:g}: {peak.per_item((n0, b0), (n1, b1)):.0f} B "
              f"(between {n0} and {n1} elements)")
    print(f"finest tips: Exudyn {ref_e}, snare {ref_s}, apart {dist(ref_e, ref_s):.2e} m")


main()
