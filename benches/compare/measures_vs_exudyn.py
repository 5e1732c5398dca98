"""Strain and curvature measures: snare against Exudyn's planar ANCF cable, in one run.

Exudyn's `ObjectANCFCable2D` measures the axial strain as |r'| - 1 and the curvature as
|r' x r''| / |r'|^2; snare's defaults are Green's strain (|r'|^2 - 1)/2 and the exact curvature
|r' x r''| / |r'|^3. snare also has Exudyn's (`axial_strain: engineering`, `bending: material`).
Two problems, each code refined until its own answer stops moving, both codes' answers printed
side by side for snare's default measures and for Exudyn's, and the largest coordinate
difference from Exudyn of every combination of the two strains and the two curvatures (which
says which measure a difference comes from):

1. the elastica: a cantilever L = 1 m, EI = 1 N m^2, EA = 1e6 N, clamped, under a dead tip load
   P with P L^2/EI = 10, static (the tip's w/L and u/L);
2. Exudyn's soft pendulum: L = 1 m, rho A = 10 kg/m, EA = 5.25e4 N, EI = 10.9375 N m^2, hinged
   at one end, released horizontal under g = 9.81 m/s^2, generalized-alpha rho_inf = 0.9 at
   h = 1e-4 s to t = 1 s (the tip's position).

usage: python3 benches/compare/measures_vs_exudyn.py [--quick]   (--quick: fewer meshes)
Needs: a release build of snare (cargo build --release) and `python3 -m pip install exudyn`.
"""

import json
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import exudyn as exu
from exudyn.itemInterface import (
    CoordinateConstraint, LoadForceVector, LoadMassProportional, MarkerBodyMass, MarkerNodeCoordinate,
    MarkerNodePosition, NodePoint2DSlope1, NodePointGround, ObjectANCFCable2D,
)

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benches" / "compare"))
import vtp  # noqa: E402
SNARE = ROOT / "target" / "release" / "snare"
# (axial strain, bending law): snare's defaults, Exudyn's, and the two mixtures that say which
# measure a difference comes from.
MEASURES = [("green", "exact"), ("engineering", "material"), ("engineering", "exact"), ("green", "material")]
ELASTICA = dict(L=1.0, rho_a=1.0, ei=1.0, ea=1e6, lam=10.0)
PENDULUM = dict(L=1.0, rho_a=10.0, ei=10.9375, ea=5.25e4, g=9.81, h=1e-4, T=1.0, rho_inf=0.9)


def exudyn_cable(n, p, clamped):
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    l = p["L"] / n
    nodes = [mbs.AddNode(NodePoint2DSlope1(referenceCoordinates=[i * l, 0, 1, 0])) for i in range(n + 1)]
    objects = [mbs.AddObject(ObjectANCFCable2D(nodeNumbers=[nodes[i], nodes[i + 1]], length=l,
                                               massPerLength=p["rho_a"], bendingStiffness=p["ei"],
                                               axialStiffness=p["ea"])) for i in range(n)]
    ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=mbs.AddNode(NodePointGround()), coordinate=0))
    for c in (0, 1, 3) if clamped else (0, 1):
        mark = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=c))
        mbs.AddObject(CoordinateConstraint(markerNumbers=[ground, mark]))
    return sc, mbs, nodes, objects


def exudyn_elastica(n):
    p = ELASTICA
    sc, mbs, nodes, _ = exudyn_cable(n, p, True)
    tip = mbs.AddMarker(MarkerNodePosition(nodeNumber=nodes[-1]))
    mbs.AddLoad(LoadForceVector(markerNumber=tip, loadVector=[0, -p["lam"] * p["ei"] / p["L"] ** 2, 0]))
    mbs.Assemble()
    s = exu.SimulationSettings()
    s.staticSolver.numberOfLoadSteps = 20
    s.staticSolver.newton.relativeTolerance = 1e-8
    s.staticSolver.verboseMode = 0
    s.solution.file.write = False
    exu.SolveStatic(mbs, s)
    x = mbs.GetNodeOutput(nodes[-1], exu.OutputVariableType.Position)
    return -x[1] / p["L"], 1 - x[0] / p["L"]


def exudyn_pendulum(n):
    p = PENDULUM
    sc, mbs, nodes, objects = exudyn_cable(n, p, False)
    for o in objects:
        mbs.AddLoad(LoadMassProportional(markerNumber=mbs.AddMarker(MarkerBodyMass(bodyNumber=o)),
                                         loadVector=[0, -p["g"], 0]))
    mbs.Assemble()
    s = exu.SimulationSettings()
    s.timeIntegration.numberOfSteps = int(round(p["T"] / p["h"]))
    s.timeIntegration.endTime = p["T"]
    s.timeIntegration.generalizedAlpha.spectralRadius = p["rho_inf"]
    s.timeIntegration.newton.relativeTolerance = 1e-10
    s.timeIntegration.verboseMode = 0
    s.solution.file.write = False
    exu.SolveDynamic(mbs, s)
    x = mbs.GetNodeOutput(nodes[-1], exu.OutputVariableType.Position)
    return x[0], x[1]


def snare(scene_text, work, name):
    scene = work / f"{name}.ron"
    scene.write_text(scene_text)
    out = work / name
    subprocess.run([str(SNARE), "run", str(scene), "--out", str(out), "--quiet", "--no-plots"]
                   + (["--frames-every", "1.0", "--frame-samples", "1"] if "dynamic" in scene_text else []),
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return out


def row(n, exudyn, tips):
    """A table row: Exudyn's tip, snare's with its own and with Exudyn's measures, and each
    combination's largest coordinate difference from Exudyn."""
    gaps = [max(abs(a - b) for a, b in zip(exudyn, t)) for t in tips]
    own, same = tips[0], tips[1]
    print(f"| {n} | {exudyn[0]:.8f}, {exudyn[1]:.8f} | {own[0]:.8f}, {own[1]:.8f} | {same[0]:.8f}, {same[1]:.8f} | "
          + " | ".join(f"{g:.1e}" for g in gaps) + " |", flush=True)


HEADER = ("| elements | Exudyn | snare (green, exact) | snare (engineering, material) | "
          + " | ".join(f"apart: {a}, {b}" for a, b in MEASURES) + " |\n|" + "---|" * (4 + len(MEASURES)))


def snare_thread(p, n, measures, rest, work, name):
    """Run snare on one straight thread of `n` elements with the problem `p`'s section, the
    (strain, bending) `measures` and the scene's `rest` (supports, loads, gravity, solver)."""
    strain, bending = measures
    return snare(f"""Scene(
    name: "{name}",
    thread: ThreadModel(section: properties(ea: {p['ea']:e}, ei: {p['ei']:e}, rho_a: {p['rho_a']:e}),
                        axial_strain: {strain}, bending: {bending}),
    threads: [ThreadSpec(start: (0.0, 0.0, 0.0), end: ({p['L']:e}, 0.0, 0.0), elements: {n})],
    {rest}
)""", work, f"{name}_{n}_{strain}_{bending}")


def snare_elastica(n, strain, bending, work):
    p = ELASTICA
    out = snare_thread(p, n, (strain, bending), f"""supports: [Support(at: NodeRef(thread: 0, node: 0), kind: clamped)],
    loads: [PointLoad(at: NodeRef(thread: 0, node: {n}), force: (0.0, 0.0, {-p['lam'] * p['ei'] / p['L'] ** 2:e}))],
    solver: static(StaticSolver(load_steps: 20, tolerance: 1e-10)),""", work, "elastica")
    d = json.loads((out / "summary.json").read_text())["loaded_nodes"][0]["displacement"]
    return -d[2] / p["L"], -d[0] / p["L"]


def snare_pendulum(n, strain, bending, work):
    p = PENDULUM
    out = snare_thread(p, n, (strain, bending), f"""supports: [Support(at: NodeRef(thread: 0, node: 0), kind: pinned)],
    gravity: uniform(g: (0.0, 0.0, {-p['g']:e})),
    solver: dynamic(DynamicSolver(integrator: generalized_alpha(rho_inf: {p['rho_inf']}), dt: {p['h']:e},
                                  duration: {p['T']:e}, output_every: {int(round(p['T'] / p['h']))})),""",
                       work, "pendulum")
    frames = ET.parse(out / "frames.pvd").getroot().findall(".//DataSet")
    points = vtp.floats(out / frames[-1].get("file"))
    return points[3 * n], points[3 * n + 2]


def main():
    quick = "--quick" in sys.argv
    meshes = (4, 16, 64) if quick else (4, 16, 32, 64)
    pendulum_meshes = (8, 16) if quick else (8, 16, 32)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        print("elastica, lambda = 10: tip (w/L, u/L)")
        print(HEADER)
        for n in meshes:
            row(n, exudyn_elastica(n), [snare_elastica(n, *m, work) for m in MEASURES])
        print("pendulum, t = 1 s: tip (x, vertical) [m]")
        print(HEADER)
        for n in pendulum_meshes:
            row(n, exudyn_pendulum(n), [snare_pendulum(n, *m, work) for m in MEASURES])


main()
