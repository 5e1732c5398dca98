"""Read snare's ParaView frames with VTK's own readers (an implementation independent of
snare's writer) and print what a test checks, as JSON.

usage: python3 read_vtk.py OUT_DIR

Reads OUT_DIR/frames.pvd (as XML: the collection format is VTK's, the reader ParaView's)
and every frame it lists with vtkXMLPolyDataReader; for each frame prints its time (from the
collection and from the TimeValue field data), the number of points, vertices and lines, the
point-data arrays with their component counts, and for the vertices (the debris spheres) their
coordinates, radii, velocities, ids, kinds, captured flags and contact forces; for the lines, the largest
tension and strain and the ids, kinds, threads and elements their points carry; for the
polygons (the rigid bodies' surfaces), their count and their points' coordinates, velocities,
ids and kinds.
"""

import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import vtk
from vtk.util.numpy_support import vtk_to_numpy


def frame(path):
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    if reader.GetErrorCode() != 0:
        raise SystemExit(f"{path}: VTK reader error {reader.GetErrorCode()}")
    poly = reader.GetOutput()
    pd = poly.GetPointData()
    arrays = {
        pd.GetArrayName(i): pd.GetArray(i).GetNumberOfComponents()
        for i in range(pd.GetNumberOfArrays())
    }
    points = vtk_to_numpy(poly.GetPoints().GetData())
    verts = vtk_to_numpy(poly.GetVerts().GetConnectivityArray()) if poly.GetNumberOfVerts() else []
    radius = vtk_to_numpy(pd.GetArray("radius"))
    velocity = vtk_to_numpy(pd.GetArray("velocity"))
    tension = vtk_to_numpy(pd.GetArray("tension"))
    ids = vtk_to_numpy(pd.GetArray("id"))
    kind = vtk_to_numpy(pd.GetArray("kind"))
    thread = vtk_to_numpy(pd.GetArray("thread"))
    element = vtk_to_numpy(pd.GetArray("element"))
    captured = vtk_to_numpy(pd.GetArray("captured"))
    contact_force = vtk_to_numpy(pd.GetArray("contact_force"))
    strain = vtk_to_numpy(pd.GetArray("strain"))
    lines = poly.GetLines()
    line_ids = vtk_to_numpy(lines.GetConnectivityArray()) if poly.GetNumberOfLines() else []
    polys = poly.GetPolys()
    poly_ids = sorted({int(i) for i in vtk_to_numpy(polys.GetConnectivityArray())}) if poly.GetNumberOfPolys() else []
    field = poly.GetFieldData().GetArray("TimeValue")
    return {
        "time_value": field.GetValue(0) if field is not None else None,
        "points": poly.GetNumberOfPoints(),
        "verts": poly.GetNumberOfVerts(),
        "lines": poly.GetNumberOfLines(),
        "line_points": int(len(line_ids)),
        "arrays": arrays,
        "spheres": [
            {
                "x": points[i].tolist(),
                "radius": float(radius[i]),
                "velocity": velocity[i].tolist(),
                "id": int(ids[i]),
                "kind": int(kind[i]),
                "captured": int(captured[i]),
                "contact_force": contact_force[i].tolist(),
            }
            for i in verts
        ],
        "max_line_tension": float(max(tension[i] for i in line_ids)) if len(line_ids) else 0.0,
        "line_ids": sorted({int(ids[i]) for i in line_ids}),
        "line_kinds": sorted({int(kind[i]) for i in line_ids}),
        "line_threads": sorted({int(thread[i]) for i in line_ids}),
        "line_elements": sorted({int(element[i]) for i in line_ids}),
        "max_line_strain": float(max(strain[i] for i in line_ids)) if len(line_ids) else 0.0,
        "polys": poly.GetNumberOfPolys(),
        "poly_points": [
            {"x": points[i].tolist(), "velocity": velocity[i].tolist(), "id": int(ids[i]), "kind": int(kind[i])}
            for i in poly_ids
        ],
    }


def main():
    out = Path(sys.argv[1])
    root = ET.parse(out / "frames.pvd").getroot()
    frames = []
    for ds in root.iter("DataSet"):
        f = frame(out / ds.get("file"))
        f["timestep"] = float(ds.get("timestep"))
        frames.append(f)
    print(json.dumps({"frames": frames}))


main()
