"""pvpython side of tests/viz/test_paraview.py: opens XDMF files with ParaView's readers and
writes what they show as JSON.

    pvpython pv_read.py OUT.json READER FILE [READER FILE ...]

READER is Xdmf3ReaderS, Xdmf3ReaderT or XDMFReader. For each file: the reader's time steps, the
number of points at each, the names of the point arrays, and at the last time the values of the
arrays id, stress_zz and normal_force and the point coordinates."""
import json
import sys

import paraview.simple as ps
from paraview import servermanager as sm


def open_reader(kind, path):
    if kind == "XDMFReader":
        return ps.XDMFReader(FileNames=[path])
    return getattr(ps, kind)(FileName=[path])


def first_dataset(obj):
    """The dataset of a reader's output (a multiblock's first leaf), or None."""
    while obj is not None and obj.IsA("vtkCompositeDataSet"):
        it = obj.NewIterator()
        it.InitTraversal()
        obj = None if it.IsDoneWithTraversal() else it.GetCurrentDataObject()
    return obj


def read(kind, path):
    r = open_reader(kind, path)
    r.UpdatePipelineInformation()
    times = r.TimestepValues
    times = [] if times is None else ([times] if isinstance(times, float) else list(times))
    counts = []
    for t in times:
        r.UpdatePipeline(t)
        counts.append(r.GetDataInformation().GetNumberOfPoints())
    out = {"times": times, "points": counts, "arrays": [], "last": {}}
    if times:
        r.UpdatePipeline(times[-1])
        d = first_dataset(sm.Fetch(r))
        if d is not None:
            pd = d.GetPointData()
            out["arrays"] = sorted(pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays()))
            for name in ("id", "stress_zz", "normal_force"):
                a = pd.GetArray(name)
                if a is not None and a.GetNumberOfComponents() == 1:
                    out["last"][name] = [a.GetValue(i) for i in range(a.GetNumberOfTuples())]
            out["last"]["points"] = [list(d.GetPoint(i)) for i in range(d.GetNumberOfPoints())]
    ps.Delete(r)
    return out


def main():
    result = {}
    args = sys.argv[2:]
    for kind, path in zip(args[0::2], args[1::2]):
        result[f"{kind} {path}"] = read(kind, path)
        print(f"pv_read: {kind} {path}: {len(result[f'{kind} {path}']['times'])} times",
              flush=True)
    with open(sys.argv[1], "w") as f:
        json.dump(result, f)


main()
