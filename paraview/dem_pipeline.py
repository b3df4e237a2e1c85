"""Shared ParaView pipeline for the DEM output in OUTDIR/vtk (particles, contacts, walls).

Imported by render.py, animate.py and make_state.py so that the still image, the animation
and the saved state all have the same look. Runs inside pvbatch (paraview.simple).
"""
import json
import math
import os
import sys

from paraview import simple as pv


def fail(msg):
    """One-line error and exit status 1: these scripts are run from shell tests."""
    sys.stderr.write("error: %s\n" % msg)
    sys.exit(1)


def timesteps(reader):
    # A PVD with a single entry still yields a list property; make it a plain list.
    return [float(t) for t in reader.TimestepValues]


def open_output(outdir):
    """PVD readers for the three streams. Only particles are required: a scene may have no
    walls, and a contacts stream is optional too."""
    vtk = os.path.join(outdir, "vtk")
    if not os.path.isdir(vtk):
        fail("%s does not exist (run a case with --vtk-every N --out %s)" % (vtk, outdir))
    streams = {}
    for name in ("particles", "contacts", "walls"):
        path = os.path.join(vtk, name + ".pvd")
        if os.path.isfile(path):
            streams[name] = pv.PVDReader(registrationName=name + ".pvd", FileName=path)
        elif name == "particles":
            fail("%s is missing" % path)
        else:
            streams[name] = None
    if not timesteps(streams["particles"]):
        fail("%s has no frames" % os.path.join(vtk, "particles.pvd"))
    return streams


def case_title(outdir):
    """'column (pournin)' from summary.json, if the run wrote one."""
    try:
        with open(os.path.join(outdir, "summary.json")) as f:
            s = json.load(f)
        return "%s (%s)" % (s.get("case", "?"), s.get("model", "?"))
    except (OSError, ValueError):
        return os.path.basename(os.path.normpath(outdir))


def _range(arrays, name, comp=0):
    a = arrays[name] if name in arrays.keys() else None
    if a is None:
        return None
    lo, hi = a.GetRange(comp)
    return (lo, hi) if lo <= hi else None


def scan(streams):
    """Ranges and bounds over ALL frames, so that colours, tube radii and the camera stay
    fixed through an animation instead of being rescaled frame by frame."""
    p, c = streams["particles"], streams["contacts"]
    times = timesteps(p)
    st = {"times": times, "speed": [0.0, 0.0], "vz": [0.0, 0.0], "ke": [0.0, 0.0],
          "fmax": 0.0, "rmax": 0.0, "rmin": float("inf"), "ncontacts": [],
          "bounds": [float("inf"), -float("inf")] * 3}
    for t in times:
        p.UpdatePipeline(t)
        pd = p.PointData
        for key, name, comp in (("speed", "velocity", -1), ("vz", "velocity", 2),
                                ("ke", "kinetic_energy", 0)):
            r = _range(pd, name, comp)
            if r:
                st[key] = [min(st[key][0], r[0]), max(st[key][1], r[1])]
        st["ngrains"] = max(st.get("ngrains", 0), p.GetDataInformation().GetNumberOfPoints())
        r = _range(pd, "radius")
        if r:
            st["rmin"], st["rmax"] = min(st["rmin"], r[0]), max(st["rmax"], r[1])
        b = p.GetDataInformation().GetBounds()
        for k in range(3):
            st["bounds"][2 * k] = min(st["bounds"][2 * k], b[2 * k])
            st["bounds"][2 * k + 1] = max(st["bounds"][2 * k + 1], b[2 * k + 1])
        n = 0
        if c is not None:
            c.UpdatePipeline(t)
            n = c.GetDataInformation().GetNumberOfCells()
            r = _range(c.CellData, "normal_force") if n else None
            if r:
                st["fmax"] = max(st["fmax"], abs(r[0]), abs(r[1]))
        st["ncontacts"].append(n)
    if st["rmax"] <= 0.0:
        st["rmin"] = st["rmax"] = 1e-3
    # Grain centres -> grain surfaces, then the walls (one static frame).
    for k in range(3):
        st["bounds"][2 * k] -= st["rmax"]
        st["bounds"][2 * k + 1] += st["rmax"]
    w = streams["walls"]
    if w is not None:
        w.UpdatePipeline(timesteps(w)[0] if timesteps(w) else 0.0)
        if w.GetDataInformation().GetNumberOfCells():
            b = w.GetDataInformation().GetBounds()
            for k in range(3):
                st["bounds"][2 * k] = min(st["bounds"][2 * k], b[2 * k])
                st["bounds"][2 * k + 1] = max(st["bounds"][2 * k + 1], b[2 * k + 1])
    if st["fmax"] <= 0.0:
        st["fmax"] = 1.0
    return st


GRAIN_COLOURS = {
    # key: (array, component, scalar-bar title, colour map)
    "speed": ("velocity", "Magnitude", "grain speed (m/s)", "Blues"),
    "vz": ("velocity", "Z", "grain velocity v_z (m/s)", "Cool to Warm"),
    "ke": ("kinetic_energy", None, "kinetic energy (J)", "Blues"),
}


def _scalar_bar(lut, view, title, x):
    bar = pv.GetScalarBar(lut, view)
    bar.Title = title
    bar.ComponentTitle = ""
    bar.WindowLocation = "Any Location"
    bar.Orientation = "Vertical"
    bar.Position = [x, 0.12]
    bar.ScalarBarLength = 0.4
    bar.TitleColor = bar.LabelColor = [0.1, 0.1, 0.1]
    bar.TitleFontSize = 14
    bar.LabelFontSize = 13
    bar.RangeLabelFormat = "%.4g"
    bar.Visibility = 1
    return bar


BRANCHES = ["none", "loading (1)", "unloading (2a)", "final elastic (2b)", "reloading (3)",
            "force free", "sliding"]  # models/common.hpp, Branch
BRANCH_RGB = [[0.6, 0.6, 0.6], [0.84, 0.15, 0.16], [0.12, 0.47, 0.71], [0.17, 0.63, 0.17],
              [1.0, 0.5, 0.05], [0.58, 0.4, 0.74], [0.55, 0.34, 0.29]]


def _cut(source, st, name):
    """Remove the near half (y below the middle of the scene, on the camera's side): the
    section through a bed shows the crater and the force network under the projectile."""
    mid = 0.5 * (st["bounds"][2] + st["bounds"][3])
    clip = pv.Clip(registrationName=name, Input=source)
    clip.ClipType = "Plane"
    clip.ClipType.Origin = [0.0, mid, 0.0]
    clip.ClipType.Normal = [0.0, 1.0, 0.0]
    clip.Crinkleclip = 1  # whole grains and whole tubes, not sliced ones
    clip.Invert = 0  # keep y > middle
    return clip


def frame_ranges(streams, st, t):
    """Colour and tube ranges of the frame at time t alone (a still image of a settled bed:
    the all-frames maxima belong to the rain's first impacts)."""
    p, c = streams["particles"], streams["contacts"]
    p.UpdatePipeline(t)
    pd = p.PointData
    for key, name, comp in (("speed", "velocity", -1), ("vz", "velocity", 2), ("ke", "kinetic_energy", 0)):
        r = _range(pd, name, comp)
        if r:
            st[key] = list(r)
    if c is not None:
        c.UpdatePipeline(t)
        r = _range(c.CellData, "normal_force") if c.GetDataInformation().GetNumberOfCells() else None
        if r:
            st["fmax"] = max(abs(r[0]), abs(r[1])) or 1.0


def build(streams, st, view, grain_colour="speed", title=None, contact_colour="force", cut=False):
    """Grains as true-size spheres, contacts as tubes of force-dependent radius coloured by
    normal force or by the model's branch (Fig. 2), walls translucent, time and contact
    count annotated. cut: the near half removed (y below the middle), a section of a bed."""
    view.UseColorPaletteForBackground = 0
    view.Background = [1.0, 1.0, 1.0]
    view.OrientationAxesVisibility = 0
    view.EnableRenderOnInteraction = 0
    proxies = {}

    # Grains. The sphere source has radius 1 and scale factor 1, so every sphere's radius
    # is exactly the grain's 'radius'.
    p = streams["particles"]
    glyph = pv.Glyph(registrationName="grains", Input=p, GlyphType="Sphere")
    glyph.ScaleArray = ["POINTS", "radius"]
    glyph.ScaleFactor = 1.0
    glyph.OrientationArray = ["POINTS", "No orientation array"]
    glyph.GlyphMode = "All Points"
    glyph.GlyphType.Radius = 1.0
    # A bed has thousands of grains: coarser spheres keep the frame cheap and look the same.
    many = st.get("ngrains", 0) > 2000
    glyph.GlyphType.ThetaResolution = 12 if many else 40
    glyph.GlyphType.PhiResolution = 8 if many else 24
    shown = _cut(glyph, st, "grains, near half") if cut else glyph
    grep = pv.Show(shown, view)
    array, comp, bar_title, cmap = GRAIN_COLOURS[grain_colour]
    pv.ColorBy(grep, ("POINTS", array, comp) if comp else ("POINTS", array))
    glut = pv.GetColorTransferFunction(array)
    glut.ApplyPreset(cmap, True)
    if cmap == "Blues":  # ParaView's Blues runs dark to white; slow grains should be pale
        glut.InvertTransferFunction()
    glut.AutomaticRescaleRangeMode = "Never"
    if comp:
        glut.VectorMode = "Magnitude" if comp == "Magnitude" else "Component"
        glut.VectorComponent = {"Magnitude": 0, "X": 0, "Y": 1, "Z": 2}[comp]
    lo, hi = st[grain_colour]
    if grain_colour == "vz":  # diverging map: keep zero in the middle
        m = max(abs(lo), abs(hi), 1e-12)
        lo, hi = -m, m
    if hi <= lo:
        hi = lo + 1e-12
    glut.RescaleTransferFunction(lo, hi)
    # Translucent so that the contact tubes, which run from centre to centre, show inside.
    grep.Opacity = 0.2 if many else 0.35
    grep.Specular = 0.3
    _scalar_bar(glut, view, bar_title, 0.04)
    proxies["grains"] = glyph

    # Contacts. Tube's "By Scalar" radius is normalised by each frame's own force range
    # (and degenerates with one contact), so the radius is computed here against the
    # all-frames maximum and applied with "By Absolute Scalar".
    c = streams["contacts"]
    if c is not None:
        c2p = pv.CellDatatoPointData(registrationName="contact point data", Input=c)
        c2p.PassCellData = 1
        surf = pv.ExtractSurface(registrationName="contact lines", Input=c2p)
        r0, r1 = 0.12 * st["rmin"], 0.45 * st["rmin"]
        calc = pv.Calculator(registrationName="tube radius", Input=surf)
        calc.ResultArrayName = "tube_radius"
        calc.Function = "%.6g + %.6g*abs(normal_force)" % (r0, (r1 - r0) / st["fmax"])
        tube = pv.Tube(registrationName="contact tubes", Input=calc)
        tube.Scalars = ["POINTS", "tube_radius"]
        tube.VaryRadius = "By Absolute Scalar"
        tube.Radius = 1.0
        tube.NumberofSides = 24
        tube.Capping = 1
        tube.NumberofSides = 8 if many else 24
        trep = pv.Show(_cut(tube, st, "tubes, near half") if cut else tube, view)
        # Set directly: ColorBy would try to rescale on a frame with no contacts.
        if contact_colour == "branch":
            blut = pv.GetColorTransferFunction("branch")
            trep.ColorArrayName = ["POINTS", "branch"]
            trep.LookupTable = blut
            blut.InterpretValuesAsCategories = 1
            blut.AnnotationsInitialized = 1
            blut.Annotations = sum(([str(k), b] for k, b in enumerate(BRANCHES)), [])
            blut.IndexedColors = sum(BRANCH_RGB, [])
            _scalar_bar(blut, view, "branch (Fig. 2)", 0.81)
        else:
            flut = pv.GetColorTransferFunction("normal_force")
            trep.ColorArrayName = ["POINTS", "normal_force"]
            trep.LookupTable = flut
            flut.ApplyPreset("Inferno (matplotlib)", True)
            flut.AutomaticRescaleRangeMode = "Never"
            flut.RescaleTransferFunction(0.0, st["fmax"])
            _scalar_bar(flut, view, "normal force (N)", 0.81)
        proxies["tubes"] = tube

        count = pv.PythonAnnotation(registrationName="contact count", Input=c)
        count.ArrayAssociation = "Cell Data"
        count.Expression = "'%d contact(s)' % input.GetNumberOfCells()"
        crep = pv.Show(count, view)
        crep.WindowLocation = "Lower Left Corner"
        crep.FontSize = 16
        crep.Color = [0.1, 0.1, 0.1]

    # Walls: one static frame, so the reader keeps showing it at every later time.
    w = streams["walls"]
    if w is not None:
        wrep = pv.Show(w, view)
        wrep.ColorArrayName = ["POINTS", ""]
        wrep.AmbientColor = wrep.DiffuseColor = [0.55, 0.6, 0.68]
        wrep.Opacity = 0.35
        proxies["walls"] = w

    # Time in ms: AnnotateTime in 5.11 has no scale, PythonAnnotation does the arithmetic.
    clock = pv.PythonAnnotation(registrationName="time", Input=p)
    clock.ArrayAssociation = "Point Data"
    clock.Expression = "'t = %.3f ms' % (t_value*1e3)"
    krep = pv.Show(clock, view)
    krep.WindowLocation = "Upper Left Corner"
    krep.FontSize = 18
    krep.Color = [0.1, 0.1, 0.1]

    if title:
        text = pv.Text(registrationName="title", Text=title)
        xrep = pv.Show(text, view)
        xrep.WindowLocation = "Upper Right Corner"
        xrep.FontSize = 16
        xrep.Color = [0.1, 0.1, 0.1]
    return proxies


def fit_camera(view, bounds, size, azimuth=30.0, elevation=18.0, angle=30.0):
    """Perspective camera looking slightly down on the scene, at the distance where the
    box's 8 corners all fit. Tighter than ResetCamera's bounding sphere, which leaves a
    tall thin column small in a landscape image; the side margins keep the scalar bars
    clear of the scene."""
    ctr = [(bounds[2 * k] + bounds[2 * k + 1]) / 2.0 for k in range(3)]
    az, el = math.radians(azimuth), math.radians(elevation)
    d = [math.sin(az) * math.cos(el), -math.cos(az) * math.cos(el), math.sin(el)]
    up = [-d[2] * d[0], -d[2] * d[1], 1.0 - d[2] * d[2]]  # z made orthogonal to d
    n = math.sqrt(sum(u * u for u in up))
    up = [u / n for u in up]
    right = [up[1] * d[2] - up[2] * d[1], up[2] * d[0] - up[0] * d[2],
             up[0] * d[1] - up[1] * d[0]]
    ty = math.tan(math.radians(angle) / 2.0)
    tx = ty * size[0] / float(size[1]) * 0.62  # the scalar bars take the side strips
    dist = 0.0
    for i in range(8):
        corner = [bounds[2 * k + ((i >> k) & 1)] for k in range(3)]
        rel = [corner[k] - ctr[k] for k in range(3)]
        x = sum(rel[k] * right[k] for k in range(3))
        y = sum(rel[k] * up[k] for k in range(3))
        z = sum(rel[k] * d[k] for k in range(3))
        dist = max(dist, z + abs(x) / tx, z + abs(y) / (ty * 0.86))  # room for the text
    view.CameraFocalPoint = ctr
    view.CameraPosition = [ctr[k] + dist * d[k] for k in range(3)]
    view.CameraViewUp = up
    view.CameraViewAngle = angle
    view.CameraParallelProjection = 0
    view.CenterOfRotation = ctr


def make_view(size):
    view = pv.CreateView("RenderView")
    view.ViewSize = list(size)
    # pvbatch puts no view in a layout; the GUI shows only views in one (saved state).
    layout = pv.CreateLayout("DEM")
    pv.AssignViewToLayout(view=view, layout=layout, hint=0)
    layout.SetSize(*size)
    pv.SetActiveView(view)
    return view


def setup(outdir, size, grain_colour="speed", check=None, contact_colour="force", cut=False,
          range_frame=None):
    """Readers, scan, view, pipeline and camera in one call. check(st) runs before any
    view exists: failing after that makes pvbatch's exit print X errors."""
    streams = open_output(outdir)
    st = scan(streams)
    if check:
        check(st)
    if range_frame is not None:  # an index, or a function of st giving one
        k = range_frame(st) if callable(range_frame) else range_frame
        frame_ranges(streams, st, st["times"][k])
    view = make_view(size)
    build(streams, st, view, grain_colour, case_title(outdir), contact_colour, cut)
    fit_camera(view, st["bounds"], size)
    scene = pv.GetAnimationScene()
    scene.UpdateAnimationUsingDataTimeSteps()
    scene.PlayMode = "Snap To TimeSteps"
    return streams, st, view, scene


def pick_frame(st, frame=None, time=None):
    """Index of the requested frame: --frame K (negative counts from the end, default the
    last) or the frame nearest to --time T (s)."""
    times = st["times"]
    if time is not None:
        return min(range(len(times)), key=lambda i: abs(times[i] - time))
    k = -1 if frame is None else frame
    if not -len(times) <= k < len(times):
        fail("frame %d out of range: there are %d frames (0..%d)" % (k, len(times), len(times) - 1))
    return k % len(times)


def show_time(view, scene, t):
    scene.AnimationTime = t
    view.ViewTime = t
    pv.Render(view)
