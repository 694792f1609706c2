"""Build the parts of a design and export them: STEP, STL, DXF, written whole or not at all."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from build123d import Axis, Compound, Unit, export_step

from ..drive import Drive
from ..model.design import Design, DesignError, staging_folder
from ..model.face import evaluation_sections
from .parts import CircularSpline, Flexspline, WaveGenerator, deformed_rim, ring_wire, section_deviation

FORMATS = ("step", "stl", "dxf")


@dataclass
class DriveSet:
    """The three parts, the deformed flexspline ring and the assembly at one wave-generator angle."""

    flexspline: Flexspline
    circular_spline: CircularSpline
    wave_generator: WaveGenerator
    deformed: Compound
    assembly: Compound
    seconds: dict = field(default_factory=dict)


def build_set(drive: Drive | Design, wg_angle: float = 0.0) -> DriveSet:
    """Build every part of a drive (wg_angle in degrees for the assembly)."""
    drive = Drive.of(drive)
    seconds = {}
    start = time.perf_counter()
    fs = Flexspline(drive)
    seconds["flexspline"] = time.perf_counter() - start
    start = time.perf_counter()
    cs = CircularSpline(drive)
    seconds["circular_spline"] = time.perf_counter() - start
    start = time.perf_counter()
    wg = WaveGenerator(drive)
    seconds["wave_generator"] = time.perf_counter() - start
    start = time.perf_counter()
    rim = deformed_rim(drive, wg_angle)
    cam = wg.rotate(Axis.Z, -wg_angle) if wg_angle else wg  # beta grows clockwise
    # the assembly holds its own nodes: a shape made a child elsewhere no longer exports alone
    nodes = [
        Compound(obj=shape.wrapped, label=shape.label, color=shape.color)
        for shape in (cs, cam, rim)
    ]
    assembly = Compound(children=nodes)
    assembly.label = f"{drive.name}_assembly"
    seconds["assembly"] = time.perf_counter() - start
    return DriveSet(fs, cs, wg, rim, assembly, seconds)


#: Largest angle (rad) between neighbouring facets' normals of an STL file.
STL_ANGULAR_TOLERANCE = 0.1


def _write_step(shape, path):
    try:
        written = export_step(shape, str(path), unit=Unit.MM)
    except RuntimeError as err:  # build123d raises where OCCT's writer reports a failure
        raise RuntimeError(f"{path.name}: the STEP writer failed ({err})") from err
    if not written:
        raise RuntimeError(f"{path.name}: the STEP writer failed")


def _write_stl(shape, path, tolerance):
    """The shape's facets within `tolerance` mm of it (absolute: build123d's export_stl takes its deflection
    relative to each edge's size, 0.01 mm of sag on the circular spline's outside at 0.001), as binary STL."""
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.StlAPI import StlAPI_Writer

    BRepMesh_IncrementalMesh(shape.wrapped, tolerance, False, STL_ANGULAR_TOLERANCE, True).Perform()
    writer = StlAPI_Writer()
    writer.ASCIIMode = False
    if not writer.Write(shape.wrapped, str(path)):
        raise RuntimeError(f"{path.name}: the STL writer failed")


def dxf_profiles(part) -> list[tuple[str, object]]:
    """The outlines a part's DXF carries, (layer, RingOutline): the tooth ring; for flexspline teeth modified
    along the face its two end sections (the open end at z = 0, the inner end at z = face width)."""
    drive = part.drive
    if isinstance(part, Flexspline) and drive.mesh.modified:
        return [("OPEN_END", drive.flexspline_section_outline(0.0)), ("INNER_END", drive.flexspline_section_outline(1.0))]
    return [("0", part.outline)]


def _write_dxf(part, path):
    """The tooth ring's profile as DXF entities that are the solid's own curves: every flank the very
    B-spline of the STEP file (degree, knots and poles), every arc an ARC, every line a LINE; one layer per
    outline of dxf_profiles.

    (build123d's ExportDXF lowers B-splines to degree 2, which moves an involute flank by about 0.2 um.)
    """
    doc = _dxf_document()
    for layer, outline in dxf_profiles(part):
        if layer != "0":
            doc.layers.add(layer)
        _add_dxf_ring(doc.modelspace(), ring_wire(outline)[0], layer, path)
    doc.saveas(str(path))


def _dxf_document():
    import ezdxf

    return ezdxf.new("R2010", units=ezdxf.units.MM)


def _add_dxf_ring(msp, wire, layer: str, path) -> None:
    """Every edge of a ring's wire as its DXF entity on a layer."""
    import math

    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.GeomAbs import GeomAbs_BSplineCurve, GeomAbs_Circle, GeomAbs_Line

    attributes = {"layer": layer}
    for edge in wire.edges():
        curve = BRepAdaptor_Curve(edge.wrapped)
        first, last = curve.FirstParameter(), curve.LastParameter()
        start, end = curve.Value(first), curve.Value(last)
        kind = curve.GetType()
        if kind == GeomAbs_Line:
            msp.add_line((start.X(), start.Y()), (end.X(), end.Y()), dxfattribs=attributes)
        elif kind == GeomAbs_Circle:
            circle = curve.Circle()
            c = circle.Location()
            a0 = math.degrees(math.atan2(start.Y() - c.Y(), start.X() - c.X()))
            a1 = math.degrees(math.atan2(end.Y() - c.Y(), end.X() - c.X()))
            if circle.Axis().Direction().Z() < 0:  # parameters run clockwise: DXF arcs run counter-clockwise
                a0, a1 = a1, a0
            msp.add_arc((c.X(), c.Y()), circle.Radius(), a0, a1, dxfattribs=attributes)
        elif kind == GeomAbs_BSplineCurve:
            spline = curve.BSpline()
            if abs(first - spline.FirstParameter()) > 1e-12 or abs(last - spline.LastParameter()) > 1e-12:
                spline = spline.Copy()
                spline.Segment(first, last)
            poles = [(spline.Pole(i).X(), spline.Pole(i).Y(), 0.0) for i in range(1, spline.NbPoles() + 1)]
            knots = [spline.Knot(i) for i in range(1, spline.NbKnots() + 1) for _ in range(spline.Multiplicity(i))]
            if spline.IsRational():
                weights = [spline.Weight(i) for i in range(1, spline.NbPoles() + 1)]
                msp.add_rational_spline(poles, weights, degree=spline.Degree(), knots=knots, dxfattribs=attributes)
            else:
                msp.add_open_spline(poles, degree=spline.Degree(), knots=knots, dxfattribs=attributes)
        else:
            raise DesignError(f"{path.name}: an edge of kind {kind} has no DXF entity here")


def export_set(drive: DriveSet, out_dir: Path, formats=("step", "stl"), stl_tolerance: float = 1e-3) -> list[Path]:
    """Write the files of a drive set into out_dir; all appear, or none.

    Everything is written into a temporary folder beside out_dir first and moved
    into place only when every file is complete.
    """
    for fmt in formats:
        if fmt not in FORMATS:
            raise DesignError(f"--format = {','.join(formats)}: unknown format {fmt!r} (expected {', '.join(FORMATS)})")
    if not stl_tolerance > 0:
        raise DesignError(f"--stl-tolerance = {stl_tolerance}: must be positive")
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    parts = {
        "flexspline": drive.flexspline,
        "circular_spline": drive.circular_spline,
        "wave_generator": drive.wave_generator,
        "assembly": drive.assembly,
    }
    jobs = []  # (writer, shape name, file name)
    for name in parts:
        if "step" in formats:
            jobs.append(("step", name, f"{name}.step"))
        if "stl" in formats:
            jobs.append(("stl", name, f"{name}.stl"))
    if "dxf" in formats:
        for name in ("flexspline", "circular_spline"):
            jobs.append(("dxf", name, f"{name}_profile.dxf"))
    with staging_folder(out_dir) as staging:
        _run_jobs(jobs, parts, staging, stl_tolerance)
        out_dir.mkdir(parents=True, exist_ok=True)
        for _, _, file_name in jobs:
            os.replace(staging / file_name, out_dir / file_name)
    return [out_dir / file_name for _, _, file_name in jobs]


def _write(job, parts, staging, stl_tolerance):
    kind, name, file_name = job
    path = staging / file_name
    if kind == "step":
        _write_step(parts[name], path)
    elif kind == "stl":
        _write_stl(parts[name], path, stl_tolerance)
    else:
        _write_dxf(parts[name], path)


def _run_jobs(jobs, parts, staging, stl_tolerance):
    """Write the files; the STEP files on two forked processes where the platform has fork.

    The STEP writer is single-threaded and the assembly alone takes about as long
    as the three parts together, so two writers nearly halve the wall time. Only
    STEP is written in the children: meshing for STL uses OCCT's thread pool,
    which a forked child cannot use, so STL and DXF are written here meanwhile.
    A child that fails or hangs is stopped and its files are written here.
    """
    import multiprocessing as mp

    step_jobs = [job for job in jobs if job[0] == "step"]
    other_jobs = [job for job in jobs if job[0] != "step"]
    if "fork" not in mp.get_all_start_methods() or len(step_jobs) < 2:
        for job in jobs:
            _write(job, parts, staging, stl_tolerance)
        return
    # longest first onto the less loaded writer; a file's cost goes with its face count
    cost = {name: len(shape.faces()) for name, shape in parts.items()}
    groups, loads = [[], []], [0, 0]
    for job in sorted(step_jobs, key=lambda j: -cost[j[1]]):
        i = loads.index(min(loads))
        groups[i].append(job)
        loads[i] += cost[job[1]]
    ctx = mp.get_context("fork")
    procs = [ctx.Process(target=_write_group, args=(group, parts, staging, stl_tolerance)) for group in groups]
    for proc in procs:
        proc.start()
    try:
        for job in other_jobs:
            _write(job, parts, staging, stl_tolerance)
    finally:
        for proc in procs:
            proc.join(timeout=600)
            if proc.is_alive():
                proc.kill()
                proc.join()
    for job in step_jobs:  # anything a child did not finish
        if not (staging / job[2]).exists():
            _write(job, parts, staging, stl_tolerance)


def _write_group(group, parts, staging, stl_tolerance):
    for job in group:
        tmp = staging / f".{job[2]}.part"
        try:
            _write((job[0], job[1], tmp.name), parts, staging, stl_tolerance)
        except Exception:  # the parent writes what is missing, and says in one line why it cannot
            return
        os.replace(tmp, staging / job[2])  # a file appears only when complete


@dataclass(frozen=True)
class Built:
    """What `hdcad build` made: the files, the parts' volumes and validity, the flank deviation, and for teeth
    modified along the face the deviation of the flexspline's surfaces at each section and midway."""

    drive: Drive
    files: list
    parts: dict  # part name -> {"volume_mm3", "valid"}
    flank_deviation_um: float
    seconds: float
    out_dir: Path
    section_deviation_um: dict = None  # u -> largest distance from the exact outline of the section, um

    def to_json(self) -> dict:
        sections = None if self.section_deviation_um is None else \
            [{"u": u, "deviation_um": d} for u, d in self.section_deviation_um.items()]
        return {"files": [str(f) for f in self.files], "seconds": self.seconds, "parts": self.parts,
                "flank_deviation_um": self.flank_deviation_um, "section_deviation": sections}  # fmt: skip

    def lines(self) -> list[str]:
        lines = [f"hdcad build {self.drive.name}: {len(self.files)} files in {self.out_dir} ({self.seconds:.1f} s)"]
        for name, p in self.parts.items():
            lines.append(f"  {name}: volume {p['volume_mm3']:.3f} mm^3, valid: {'yes' if p['valid'] else 'NO'}")
        lines.append(f"  largest flank deviation from the involute: {self.flank_deviation_um:.4f} um")
        if self.section_deviation_um:
            worst = max(self.section_deviation_um.values())
            lines.append(f"  the flexspline's teeth modified along the face, a loft through {len(self.drive.solid_sections)}"
                         f" sections: largest distance from the exact outline of each section (MODEL.md 10), at the"
                         f" {len(self.section_deviation_um)} model sections and midway between them: {worst:.4f} um")  # fmt: skip
        return lines


def build(drive: Drive | Design, out_dir: Path, formats=("step", "stl"), stl_tolerance: float = 1e-3) -> Built:
    """Build the drive's parts and write their files into out_dir, whole or not at all."""
    drive = Drive.of(drive)
    for fmt in formats:
        if fmt not in FORMATS:
            raise DesignError(f"--format = {','.join(formats)}: unknown format {fmt!r} (expected {', '.join(FORMATS)})")
    drive.require_solids()
    start = time.perf_counter()
    made = build_set(drive)
    files = export_set(made, out_dir, formats, stl_tolerance)
    parts = {name: {"volume_mm3": p.volume, "valid": p.is_valid}
             for name, p in (("flexspline", made.flexspline), ("circular_spline", made.circular_spline),
                             ("wave_generator", made.wave_generator))}  # fmt: skip
    deviation = max(made.flexspline.flank_deviation, made.circular_spline.flank_deviation) * 1e3
    sections = None
    if drive.mesh.modified:
        sections = {u: d * 1e3 for u, d in section_deviation(made.flexspline, drive, measured_sections(drive)).items()}
    return Built(drive, files, parts, deviation, time.perf_counter() - start, Path(out_dir), sections)


def measured_sections(drive: Drive) -> list[float]:
    """The sections where the modified teeth's surfaces are measured: the model's and midway between them."""
    u = evaluation_sections(drive.design, "face").u
    return sorted(set(map(float, u)) | set(map(float, 0.5 * (u[:-1] + u[1:]))))
