#!/usr/bin/env pvpython
"""Render one time of a ddem run with ParaView: the particles as spheres of their radius,
coloured by a field, to a PNG. A pvpython script; Debian's ParaView needs a display, so:

    xvfb-run -a pvpython scripts/render_snapshot.py RUN_DIR --field displacement \\
        --time 1.2e-3 --out picture.png

--field is a point array of particles.xdmf (vectors by magnitude: displacement, velocity,
angular_velocity; scalars: radius, contacts, broken_bonds, id, stress_xx ... stress_xz,
strain_xx ... strain_xz) or a vector component (displacement_z, velocity_x, ...). --time picks
the snapshot nearest to T (s; default the last). --reader legacy uses ParaView's legacy
XDMFReader instead of the Xdmf3 reader (both read the file the same)."""
import argparse
import os
import sys

from paraview import simple as ps

VECTORS = ("displacement", "velocity", "angular_velocity")


def parse():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_dir", help="a ddem run directory (holds particles.xdmf)")
    ap.add_argument("--field", default="displacement")
    ap.add_argument("--time", type=float, default=None, help="s; default the last snapshot")
    ap.add_argument("--out", default="snapshot.png")
    ap.add_argument("--size", type=int, nargs=2, default=[1200, 900], metavar=("W", "H"))
    ap.add_argument("--reader", choices=("xdmf3", "legacy"), default="xdmf3")
    ap.add_argument("--resolution", type=int, default=16, help="sphere glyph resolution")
    return ap.parse_args()


def fail(msg):
    print(f"render_snapshot: {msg}", file=sys.stderr)
    sys.exit(2)


def array_and_component(field, arrays):
    """(array name, component index or None for the whole array / magnitude, bar title)."""
    if field in arrays:
        return field, None, field + (" magnitude" if field in VECTORS else "")
    base, _, c = field.rpartition("_")
    if base in VECTORS and base in arrays and c in ("x", "y", "z"):
        return base, "xyz".index(c), field
    fail(f"no field '{field}' (point arrays: {', '.join(sorted(arrays))}; vector components "
         f"as displacement_z and the like)")


def main():
    a = parse()
    xdmf = os.path.abspath(os.path.join(a.run_dir, "particles.xdmf"))
    if not os.path.isfile(xdmf):
        fail(f"no particles.xdmf in '{a.run_dir}'")
    reader = (ps.XDMFReader(FileNames=[xdmf]) if a.reader == "legacy"
              else ps.Xdmf3ReaderS(FileName=[xdmf]))
    reader.UpdatePipelineInformation()
    times = reader.TimestepValues
    times = [] if times is None else ([times] if isinstance(times, float) else list(times))
    if not times:
        fail(f"'{xdmf}' lists no snapshots")
    t = times[-1] if a.time is None else min(times, key=lambda s: abs(s - a.time))
    reader.UpdatePipeline(t)
    arrays = list(reader.PointData.keys())
    name, comp, title = array_and_component(a.field, arrays)

    glyph = ps.Glyph(Input=reader, GlyphType="Sphere")
    glyph.ScaleArray = ["POINTS", "radius"]
    glyph.ScaleFactor = 2.0  # the sphere source has radius 0.5
    glyph.GlyphMode = "All Points"
    glyph.OrientationArray = ["POINTS", "No orientation array"]
    glyph.GlyphType.ThetaResolution = a.resolution
    glyph.GlyphType.PhiResolution = a.resolution

    view = ps.CreateView("RenderView")
    view.ViewSize = a.size
    view.ViewTime = t
    view.OrientationAxesVisibility = 1
    view.Background = [1, 1, 1]
    if hasattr(view, "UseColorPaletteForBackground"):
        view.UseColorPaletteForBackground = 0
    display = ps.Show(glyph, view)
    ps.ColorBy(display, ("POINTS", name) if comp is None
               else ("POINTS", name, ["X", "Y", "Z"][comp]))
    lut = ps.GetColorTransferFunction(name)
    if comp is None and a.field in VECTORS:
        lut.VectorMode = "Magnitude"
    elif comp is not None:
        lut.VectorMode = "Component"
        lut.VectorComponent = comp
    display.RescaleTransferFunctionToDataRange(False, True)
    display.SetScalarBarVisibility(view, True)
    bar = ps.GetScalarBar(lut, view)
    bar.Title = title
    bar.ComponentTitle = ""
    bar.TitleColor = bar.LabelColor = [0, 0, 0]
    text = ps.Text(Text=f"t = {t:.4g} s")
    tdisplay = ps.Show(text, view)
    tdisplay.Color = [0, 0, 0]
    tdisplay.WindowLocation = "Upper Left Corner"

    view.CameraPosition = [1.0, -1.6, 0.8]
    view.CameraFocalPoint = [0, 0, 0]
    view.CameraViewUp = [0, 0, 1]
    view.ResetCamera()
    ps.Render(view)
    ps.SaveScreenshot(a.out, view, ImageResolution=a.size)
    print(f"render_snapshot: {a.field} at t = {t:.6g} s -> {a.out}")


main()
