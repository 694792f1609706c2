"""The loaded whole-ring model: contact faces, kinematics against MODEL.md, equilibrium, symmetry, the command."""


import numpy as np
import pytest
from conftest import TORQUE_NM as TORQUE, package

package("gmsh")
pytestmark = pytest.mark.usefixtures("ccx")

from hdcad.fem.calculix import read_dat_node_values, run_ccx  # noqa: E402
from hdcad.fem.mesh import boundary_edges, mesh_surface  # noqa: E402
from hdcad.fem.torque import PENALTY_E_PER_MM  # noqa: E402
from hdcad import Drive  # noqa: E402
from hdcad.model.meshing import curves  # noqa: E402

@pytest.fixture(scope="module")
def loaded(torque_run):
    return torque_run


def test_contact_faces_follow_calculix_numbering(tmp_path):
    """Two plane-strain blocks pressed together through a contact pair built from boundary_edges:
    the force is the uniaxial one, E' d / 2 per unit area less the penalty's overclosure."""
    E, nu, d = 1000.0, 0.3, 0.01

    def block(y0):
        def build(occ):
            return occ.addRectangle(0, y0, 0, 1, 1)

        return mesh_surface(build, "0.5", 0.5, 0.1)

    lower, lower_tri = block(0.0)
    upper, upper_tri = block(1.0)
    n = len(lower)

    def faces(nodes, tri, y):
        edges = boundary_edges(tri)
        ends = nodes[tri[edges[:, 0], edges[:, 1]]][:, 1], nodes[tri[edges[:, 0], (edges[:, 1] + 1) % 3]][:, 1]
        return edges[(np.abs(ends[0] - y) < 1e-9) & (np.abs(ends[1] - y) < 1e-9)]

    lines = ["*NODE, NSET=NALL"] + [f"{i + 1}, {x}, {y}" for i, (x, y) in enumerate(np.vstack([lower, upper]))]
    lines += ["*ELEMENT, TYPE=CPE6, ELSET=LOWER"] + [f"{e + 1}, " + ", ".join(str(k + 1) for k in t) for e, t in enumerate(lower_tri)]
    m = len(lower_tri)
    lines += ["*ELEMENT, TYPE=CPE6, ELSET=UPPER"] + [f"{m + e + 1}, " + ", ".join(str(n + k + 1) for k in t) for e, t in enumerate(upper_tri)]
    lines += ["*SURFACE, NAME=TOP_OF_LOWER"] + [f"{e + 1}, S{k + 1}" for e, k in faces(lower, lower_tri, 1.0)]
    lines += ["*SURFACE, NAME=BOTTOM_OF_UPPER"] + [f"{m + e + 1}, S{k + 1}" for e, k in faces(upper, upper_tri, 1.0)]
    bottom = np.flatnonzero(np.abs(lower[:, 1]) < 1e-9) + 1
    top = np.flatnonzero(np.abs(upper[:, 1] - 2) < 1e-9) + n + 1
    corner = int(np.flatnonzero(np.hypot(*lower.T) < 1e-9)[0]) + 1
    lines += ["*NSET, NSET=BOTTOM", ", ".join(map(str, bottom)), "*NSET, NSET=TOP", ", ".join(map(str, top))]
    K = PENALTY_E_PER_MM * E
    lines += ["*MATERIAL, NAME=M", "*ELASTIC", f"{E}, {nu}", "*SOLID SECTION, ELSET=LOWER, MATERIAL=M", "1.0",
              "*SOLID SECTION, ELSET=UPPER, MATERIAL=M", "1.0", "*SURFACE INTERACTION, NAME=I",
              "*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR", f"{K}",
              "*CONTACT PAIR, INTERACTION=I, TYPE=SURFACE TO SURFACE", "BOTTOM_OF_UPPER, TOP_OF_LOWER",
              "*STEP", "*STATIC", "*BOUNDARY", "BOTTOM, 2, 2, 0.0", f"{corner}, 1, 1, 0.0", f"TOP, 2, 2, {-d}",
              "*NODE PRINT, NSET=TOP, TOTALS=ONLY", "RF", "*END STEP", ""]  # fmt: skip
    (tmp_path / "blocks.inp").write_text("\n".join(lines))
    run_ccx(tmp_path, "blocks")
    text = (tmp_path / "blocks.dat").read_text().split("total force")[-1].split("\n")
    force = -float(next(line for line in text[1:] if line.strip()).split()[1])
    E_plane = E / (1 - nu * nu)
    pressure = E_plane * d / (2 + E_plane / K)  # two unit blocks in series and the penalty spring
    assert force == pytest.approx(pressure, rel=0.01)


def test_json_contract(loaded):
    _, line, summary, _ = loaded
    assert set(line) == {"max_von_mises_mpa", "location", "ring_theory_mpa", "torsional_stiffness_nm_per_rad",
                         "teeth_in_contact", "elements", "seconds"}  # fmt: skip
    assert line["torsional_stiffness_nm_per_rad"] > 0 and line["teeth_in_contact"] >= 2
    assert line["torsional_stiffness_nm_per_rad"] == summary["torsional_stiffness_nm_per_rad"]


def test_stiffness_is_that_of_the_tooth_pairs_in_contact(loaded):
    """An independent figure: ISO 6336-1's single stiffness of a steel spur tooth pair, c' = 14 N/(mm um) per
    mm of face width, acting along the line of action at the base radius, for the pairs in contact between
    half and full torque: K = n c' b rb^2. The FE rim, teeth and circular spline agree within a factor of 2."""
    design, _, summary, _ = loaded
    drive = Drive(design)
    pairs = 0.5 * (summary["teeth_in_contact"] + summary["teeth_in_contact_half"])
    per_pair = 14.0 * 1e3 * drive.sizes.face_width  # N/mm
    estimate = pairs * per_pair * drive.geometry.rb1**2 / 1e3  # N m / rad
    assert 0.5 < summary["torsional_stiffness_nm_per_rad"] / estimate < 2.0


def test_no_load_clearance_on_the_meshes_is_the_model_g(loaded):
    """After the cam step, before any torque, the deformed meshes' clearance of every windowed
    tooth pair is MODEL.md 4's g of that tooth: the kinematics, outlines and meshes agree."""
    design, _, summary, _ = loaded
    rows = summary["no_load_clearance"]
    assert len(rows) > 20
    fe = np.array([r["meshes_um"] for r in rows])
    model = np.array([r["model_um"] for r in rows])
    np.testing.assert_allclose(fe, model, rtol=0, atol=0.25)
    # and the model's values are the analytic curve at each tooth's own cam angle, on either lobe and flank
    # as the kinematics place it (no folding into 0..90 deg here: the placement covers the whole turn)
    cam = Drive(design).kinematics.tooth_cam_angles(0.0)[[r["tooth"] for r in rows]]
    assert cam.min() < -1.0 and cam.max() > 1.0  # teeth of both flanks and lobes
    _, g = curves(design.gear, design.mesh.planar(), cam)
    np.testing.assert_allclose(model, g[0] * 1e3, rtol=0, atol=1e-6)


def test_circular_spline_reacts_output_and_cam_torques(loaded):
    """Frictionless: the cam takes T / ratio (ratio z1/(z2 - z1)), so the circular spline reacts T (1 + 1/ratio)."""
    design, _, summary, _ = loaded
    ratio = design.gear.z1 / (design.gear.z2 - design.gear.z1)
    assert abs(summary["reaction_torque_nm"]) == pytest.approx(TORQUE * (1 + 1 / ratio), rel=2e-3)


def test_the_flanks_normal_forces_carry_the_torque(loaded):
    """Frictionless, the flanks' normal forces are all that turns the circular spline: their moment, summed from
    the deck's penalty law on the deformed meshes (flank_forces), is the circular spline's reaction (the output's
    torque and the cam's). The largest tooth carries more than the teeth's mean and less than its lobe's share."""
    design, _, summary, _ = loaded
    drive = Drive(design)
    assert summary["flank_torque_nm"] == pytest.approx(abs(summary["reaction_torque_nm"]), rel=0.03)
    mean_normal = TORQUE * 1e3 / (drive.geometry.rb1 * summary["teeth_in_contact"])  # N, along the line of action
    assert mean_normal < summary["max_tooth_force_n"] < TORQUE * 1e3 / (2 * drive.geometry.rb1)


def test_contact_on_the_closing_flanks_of_both_lobes(loaded):
    design, _, summary, _ = loaded
    z1 = design.gear.z1
    teeth = set(summary["contact_teeth"])
    assert teeth == {(k + z1 // 2) % z1 for k in teeth}  # the two lobes alike
    # a positive output rotation closes the right flanks, those of the teeth at theta > 0
    assert all(0 < (k % (z1 // 2)) < z1 // 4 for k in teeth)
    # the tooth with the smallest no-load clearance on that side carries load
    rows = [r for r in summary["no_load_clearance"] if 0 < r["tooth"] < z1 // 4]
    assert min(rows, key=lambda r: r["model_um"])["tooth"] in teeth
    # load shares out: more pairs and more rotation at the full torque than at half of it
    assert summary["teeth_in_contact"] >= summary["teeth_in_contact_half"] >= 2
    assert summary["rotation_rad"] > summary["half_rotation_rad"] > 0


def test_deck_and_results_are_written(loaded):
    _, _, summary, folder = loaded
    names = {p.name for p in folder.iterdir()}
    assert {"torque.inp", "torque.frd", "torque.dat", "summary.json"} <= names
    deck = (folder / "torque.inp").read_text()
    assert "*CONTACT PAIR" in deck and "*EQUATION" in deck and "*MODEL CHANGE, TYPE=CONTACT PAIR, ADD" in deck
    # the rotation node's value at the torque is the rotation reported
    rot = int(deck.split("*NSET, NSET=ROT\n")[1].split("\n")[0])
    assert read_dat_node_values(folder / "torque.dat", rot)[4.0][0] == pytest.approx(summary["rotation_rad"], rel=1e-6)


@pytest.mark.slow
def test_compare_runs_the_same_model_on_the_other_design(loaded, tmp_path):
    """--compare under --torque: the other design (a larger w0) through the same loaded model, its stiffness
    that of its own run, and the ratio of the two next to the seed's."""
    import json
    import subprocess
    import sys

    from hdcad.model import Mesh
    from hdcad.model.design import write_design

    design = loaded[0]
    m = design.mesh
    other_design = design.with_mesh(Mesh(m.x1, m.x2, m.h1, m.h2, m.w + 0.05, m.c))
    mine, other = tmp_path / "mine.toml", tmp_path / "other.toml"
    write_design(design, mine)
    write_design(other_design, other)

    def fem(*args):
        return subprocess.run([sys.executable, "-m", "hdcad.cli", "fem", *map(str, args), "--torque", str(TORQUE),
                               "--mesh-size", "0.4"], capture_output=True, text=True)  # fmt: skip

    run = fem(mine, "-o", tmp_path / "fem", "--compare", other)
    assert run.returncode == 0, run.stderr
    alone = fem(other, "--json", "-o", tmp_path / "alone")
    assert alone.returncode == 0, alone.stderr
    summary = json.loads((tmp_path / "fem" / "summary.json").read_text())
    theirs = json.loads(alone.stdout)["torsional_stiffness_nm_per_rad"]
    assert summary["compare"]["torsional_stiffness_nm_per_rad"] == pytest.approx(theirs, rel=1e-9)
    ratio = summary["torque"]["torsional_stiffness_nm_per_rad"] / theirs
    assert summary["compare"]["stiffness_ratio"] == pytest.approx(ratio, rel=1e-9)
    assert f"stiffness ratio mine / other: {ratio:.3f}" in run.stdout and "0.933" in run.stdout  # the seed: 3.34e4 / 3.58e4
    assert (tmp_path / "fem" / "other" / "torque.inp").exists()


@pytest.mark.slow
def test_convergence_under_torque_closes_on_the_stiffness(loaded, tmp_path):
    """--convergence under --torque (make validate): the loaded ring at 0.8, 0.4 and 0.2 mm, coarse first, the
    middle one the run itself; the torsional stiffness moves less at each halving, and the no-load clearance
    of the meshes closes on the model's."""
    import json
    import subprocess
    import sys

    from hdcad.model.design import write_design

    path = tmp_path / "mine.toml"
    write_design(loaded[0], path)
    run = subprocess.run([sys.executable, "-m", "hdcad.cli", "fem", str(path), "--torque", str(TORQUE), "--mesh-size",
                          "0.4", "--convergence", "-o", str(tmp_path / "fem")], capture_output=True, text=True)  # fmt: skip
    assert run.returncode == 0, run.stderr
    summary = json.loads((tmp_path / "fem" / "summary.json").read_text())
    rows = summary["convergence"]
    assert [r["mesh_size_mm"] for r in rows] == [0.8, 0.4, 0.2] and "mesh convergence" in run.stdout
    assert rows[1]["torsional_stiffness_nm_per_rad"] == summary["torque"]["torsional_stiffness_nm_per_rad"]
    assert rows[0]["nodes"] < rows[1]["nodes"] < rows[2]["nodes"]
    k = [r["torsional_stiffness_nm_per_rad"] for r in rows]
    assert abs(k[2] / k[1] - 1) < abs(k[1] / k[0] - 1), k
    errors = [r["no_load_clearance_error_um"] for r in rows]
    assert errors[2] <= errors[0], errors


def _one_triangle(corners):
    """Nodes and CPE6 connectivity of one straight-sided triangle (counter-clockwise corners)."""
    corners = np.asarray(corners, dtype=float)
    nodes = np.vstack([corners, [(corners[k] + corners[(k + 1) % 3]) / 2 for k in range(3)]])
    return nodes, np.array([[0, 1, 2, 3, 4, 5]])


@pytest.mark.parametrize("where", ["beyond a sharp corner", "pressed into a face"])
def test_flank_forces_read_only_what_is_pressed_in(where):
    """flank_forces on a made-up pair: a circular-spline triangle with a 27 deg corner at the origin and a
    flexspline face. Beyond the corner, where its nearest point is the corner both faces share and one face's
    own normal points back towards the point, the face is in open space: no force. Pressed 1 um into the
    triangle's lower face over 0.6 mm, it carries penalty x 1 um x 0.6 mm x the face width, normal to that face."""
    from hdcad.fem.torque import _Model, flank_forces

    cs_nodes, cs_tri = _one_triangle([(0.0, 0.0), (1.0, 0.0), (1.0, 0.5)])
    if where == "beyond a sharp corner":
        fs_nodes, fs_tri = _one_triangle([(-0.05, 0.02), (-0.3, 0.005), (-0.05, -0.01)])
        fs_face = [0, 2]  # (-0.05, -0.01) to (-0.05, 0.02): every point's nearest is the corner
    else:
        fs_nodes, fs_tri = _one_triangle([(0.2, 0.001), (0.8, 0.001), (0.5, -0.3)])
        fs_face = [0, 0]  # along y = 0.001, from x 0.2 to 0.8
    model = _Model(fs_nodes, fs_tri, cs_nodes, cs_tri, bore=np.zeros(0, int), outer=np.zeros(0, int),
                   fs_faces=np.array([fs_face]), cs_faces=np.array([[0, 0], [0, 1], [0, 2]]), teeth=np.array([0]),
                   spaces=np.array([0]))  # fmt: skip
    penalty, width = 1e6, 10.0
    flanks = flank_forces(model, fs_nodes, cs_nodes, penalty, width, 1)
    if where == "beyond a sharp corner":
        assert flanks.per_tooth[0] == 0.0 and np.all(flanks.on_cs == 0.0)
    else:
        assert flanks.per_tooth[0] == pytest.approx(penalty * 1e-3 * 0.6 * width, rel=1e-9)
        np.testing.assert_allclose(flanks.on_cs[0], [0.0, penalty * 1e-3 * 0.6 * width], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(flanks.acting_at[0], [0.5, 0.001], atol=1e-9)
