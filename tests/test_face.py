"""The face width (MODEL.md 10): sections, coning, modified teeth, the face's figures and verdict."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from bruteforce import Reference
from conftest import ROOT, planar

from hdcad.cli import main
from hdcad.model import curves, derive, evaluate, load_design
from hdcad.model.analysis import analyze
from hdcad.model.design import Coning, Mesh, write_design
from hdcad.model.face import evaluate_face, evaluation_sections, face_of

TEMPLATE = ROOT / "templates" / "xb60-initial.toml"
#: The planar optimum (the section objective's, `make run` before the face) and a tapered, crowned design.
PLANAR_OPTIMUM = Mesh(2.5952, 2.5178, 1.9, 1.5030, 0.8924, 0.9)
MODIFIED = Mesh(2.0136, 2.0736, 2.0445, 1.30, 1.035, 0.9, -0.3133, -0.0762)


@pytest.fixture(scope="module")
def design():
    return load_design(TEMPLATE)


def _section_file_mesh(design, mesh, u):
    """MODEL.md 10's equivalent design of section u, from the page's formulas (not hdcad's code)."""
    cad = design.extra.get("cad", {})
    L, t, F = cad.get("cup_length", 42.0), cad.get("diaphragm_thickness", 1.2), cad.get("face_width", 10.0)
    u_d = design.coning.design_section
    s = (L - t - u * F) / (L - t - u_d * F)
    x1 = mesh.x1 + mesh.taper * (u_d - u) + mesh.crowning * (u - u_d) ** 2
    return Mesh(x1, mesh.x2, mesh.h1, mesh.h2, s * mesh.w, mesh.c - (s - 1) * mesh.w), s


def test_sections_of_the_linear_law(design):
    face = face_of(design)
    assert face.law == "linear" and face.open_end == pytest.approx(42.0 - 1.2) and face.face_width == 10.0
    s = face.sections()
    np.testing.assert_allclose(s.u, [0, 0.25, 0.5, 0.75, 1])
    np.testing.assert_allclose(s.distance_mm, 40.8 - 10 * s.u)
    np.testing.assert_allclose(s.scale, (40.8 - 10 * s.u) / 35.8, rtol=1e-15)
    np.testing.assert_allclose(s.weights, [1 / 8, 1 / 4, 1 / 4, 1 / 4, 1 / 8])
    assert s.design_index == 2 and s.scale[2] == 1.0
    # the 49.9 um at each end of the template's cup, for the planar optimum's w0
    w0 = PLANAR_OPTIMUM.w * 0.4
    assert (s.scale[0] - 1) * w0 * 1e3 == pytest.approx(49.85, abs=0.01)
    four = replace(design, coning=Coning("linear", 0.5, 4)).coning
    rows = face_of(replace(design, coning=four)).sections()
    np.testing.assert_allclose(rows.u, [0, 1 / 3, 0.5, 2 / 3, 1])  # the design section checked, not averaged
    np.testing.assert_allclose(rows.weights, [1 / 6, 1 / 3, 0.0, 1 / 3, 1 / 6])


def test_without_coning_and_with_straight_teeth_the_face_is_the_design_section(design):
    flat = replace(design, coning=Coning("none"))
    assert evaluation_sections(flat, "face").count == 1
    report = analyze(flat.with_mesh(PLANAR_OPTIMUM))
    assert "sections" not in report and report["objective"]["kind"] == "section"
    ev = evaluate(design.gear, PLANAR_OPTIMUM.planar(), design.criteria)
    assert report["phi_a_deg"] == math.degrees(ev.phi_a[0]) and report["feasible"] == bool(ev.feasible[0])
    # straight teeth without coning, but a taper: the sections differ and are all judged (s = 1 everywhere)
    tapered = analyze(flat.with_mesh(replace(PLANAR_OPTIMUM, taper=0.2)))
    assert [row["scale"] for row in tapered["sections"]] == [1.0] * 5
    assert tapered["sections"][0]["x1"] == pytest.approx(PLANAR_OPTIMUM.x1 + 0.1)


def test_a_very_long_cup_with_straight_teeth_reproduces_the_planar_figures(design):
    long_cup = replace(design, extra={"cad": {"cup_length": 1e12}}).with_mesh(PLANAR_OPTIMUM)
    report = analyze(long_cup)
    flat = analyze(planar(design).with_mesh(PLANAR_OPTIMUM))
    assert len(report["sections"]) == 5
    for row in report["sections"]:
        assert row["scale"] == pytest.approx(1.0, abs=1e-11)
        assert row["phi_a_deg"] == pytest.approx(flat["phi_a_deg"], abs=1e-7)
        assert row["g_min_um"] == pytest.approx(flat["constraints"]["g3"] + design.criteria.J0_um, abs=1e-7)
        assert row["exit_clearance_um"] == pytest.approx(flat["exit_clearance_um"], abs=1e-7)
        for name, value in flat["constraints"].items():
            assert row["constraints"][name] == pytest.approx(value, abs=1e-7)
    assert report["phi_a_face_deg"] == pytest.approx(flat["phi_a_deg"], abs=1e-7)
    assert report["F_face"] == pytest.approx(flat["objective"]["F"], abs=1e-7)
    assert report["feasible"] == flat["feasible"]


def test_every_section_is_its_equivalent_design_analysed_by_the_command_line(design, tmp_path, capsys):
    """The face's figures of each section equal `hdcad analyze --json` of that section's design file, written out
    from MODEL.md 10's formulas: the section code against the planar code."""
    modified = design.with_mesh(MODIFIED)
    report = analyze(modified)
    assert len(report["sections"]) == 5
    for row in report["sections"]:
        mesh, s = _section_file_mesh(design, MODIFIED, row["u"])
        assert row["scale"] == pytest.approx(s, rel=1e-14) and row["x1"] == pytest.approx(mesh.x1, abs=1e-14)
        path = tmp_path / f"section-{row['u']:g}.toml"
        write_design(replace(planar(design), name=path.stem).with_mesh(mesh), path)
        assert main(["analyze", str(path), "--json"]) == 0
        alone = json.loads(capsys.readouterr().out)
        assert row["phi_a_deg"] == pytest.approx(alone["phi_a_deg"], abs=1e-9)
        assert row["exit_clearance_um"] == pytest.approx(alone["exit_clearance_um"], abs=1e-9)
        assert row["g_min_um"] == pytest.approx(alone["constraints"]["g3"] + design.criteria.J0_um, abs=1e-9)
        assert row["constraints"] == pytest.approx(alone["constraints"], abs=1e-9)
        assert row["feasible"] == alone["feasible"]
        assert row["w0_um"] == pytest.approx(alone["w0_mm"] * 1e3, abs=1e-9)
        assert row["backlash_um"] == pytest.approx(alone["backlash_um"], abs=1e-9, nan_ok=True)


def test_face_figures_are_the_trapezoidal_mean_and_the_verdict_of_every_section(design):
    report = analyze(design.with_mesh(MODIFIED))
    rows = report["sections"]
    weights = np.array([1, 2, 2, 2, 1]) / 8
    assert report["phi_a_face_deg"] == pytest.approx(sum(w * r["phi_a_deg"] for w, r in zip(weights, rows)), abs=1e-12)
    assert report["phi_a_min_deg"] == min(r["phi_a_deg"] for r in rows)
    assert report["F_face"] == pytest.approx(report["phi_a_face_deg"] - 1.5 * MODIFIED.w * 0.4, abs=1e-12)
    assert report["feasible_face"] == all(r["feasible"] for r in rows)
    assert report["feasible"] == (report["feasible_face"] and report["feasible_section"])


def test_the_planar_optimum_interferes_along_the_face(design):
    """The section objective's optimum holds J0 at its design section only: the figures the issue measured
    independently, to 0.1 um (they were taken on the 0.25 deg grid, refined)."""
    report = analyze(design.with_mesh(PLANAR_OPTIMUM))
    g = [row["g_min_um"] for row in report["sections"]]
    np.testing.assert_allclose(g, [-13.9, -5.3, 2.0, -8.5, -18.4], atol=0.1)
    assert not report["feasible_face"] and not report["feasible"]
    assert report["sections"][3]["phi_a_deg"] == 0.0
    assert [row["g_min_um"] < 0 for row in report["sections"]] == [True, True, False, True, True]


@pytest.mark.parametrize("u", [0.0, 1.0])
def test_sections_against_the_brute_force_of_their_own_definition(design, u):
    """c and g of a section of a coned, tapered and crowned face: the equivalent planar design in the compiled model
    against the dense brute force of the section as MODEL.md 10 states it (a cam deforming the rim by w0 s, the
    profile shift x1(u), the design section's circular spline)."""
    face = face_of(design)
    s = float(face.scale(u))
    ref = Reference.section(design.gear, MODIFIED.planar(), MODIFIED.taper, MODIFIED.crowning, u, 0.5, s)
    sections = face.sections()._replace(u=np.array([u]), distance_mm=face.distance([u]), scale=np.array([s]),
                                        weights=np.array([1.0]))  # fmt: skip
    fe = evaluate_face(design, MODIFIED.vector(), sections)
    x = fe.designs[0, 0]
    theta = np.radians([0.0, 3.1, 7.7, 14.2, 30.0, 55.0])
    c, g = curves(design.gear, x, theta)
    geometry = derive(design.gear, [x])
    assert geometry.ra2[0] == pytest.approx(ref.ra2, abs=1e-12) and geometry.a[0] == pytest.approx(ref.a, abs=1e-12)
    compared = 0
    for k, t in enumerate(theta):
        c_ref = ref.backlash(t)
        if math.isnan(c_ref):
            assert math.isnan(c[0, k])
        else:
            assert c[0, k] == pytest.approx(c_ref, abs=1e-5)
        g_ref = ref.clearance(t)
        if abs(g_ref) < 0.9 * ref.REACH:
            compared += 1
            assert g[0, k] == pytest.approx(g_ref, abs=1e-5)
    assert compared >= 3


def test_every_section_keeps_the_circular_spline(design):
    fe = evaluate_face(design, MODIFIED.vector(), face_of(design).sections())
    geometry = fe.evaluation.geometry
    one = derive(design.gear, [MODIFIED.planar()])
    np.testing.assert_allclose(geometry.ra2, one.ra2[0], atol=1e-12)
    np.testing.assert_allclose(geometry.rf2, one.rf2[0], atol=1e-12)
    np.testing.assert_allclose(geometry.w0, fe.sections.scale * MODIFIED.w * 0.4, rtol=1e-14)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ({"coning": {"design_section": 1.5}}, r"coning\.design_section = 1\.5"),
        ({"coning": {"sections": 1}}, r"coning\.sections = 1"),
        ({"coning": {"sections": 2.5}}, r"coning\.sections = 2\.5"),
        ({"coning": {"law": "cubic"}}, r"coning\.law = 'cubic'"),
        ({"coning": {"steps": 3}}, r"coning\.steps = 3: unknown key"),
        ({"optimizer": {"bounds": {"taper": [1.0, -1.0]}}}, r"optimizer\.bounds\.taper = \[1\.0, -1\.0\]"),
        ({"criteria": {"objective": "both"}}, r"criteria\.objective = 'both'"),
        ({"mesh": {"crowning": "none"}}, r"mesh\.crowning = 'none'"),
    ],
)
def test_bad_face_input_is_one_line_and_writes_nothing(tmp_path, capsys, edit, message):
    import re
    import tomllib

    import tomli_w

    data = tomllib.loads(TEMPLATE.read_text())
    for section, values in edit.items():
        table = data.setdefault(section, {})
        for key, value in values.items():
            if isinstance(value, dict):
                table.setdefault(key, {}).update(value)
            else:
                table[key] = value
    bad = tmp_path / "bad.toml"
    bad.write_text(tomli_w.dumps(data))
    out = tmp_path / "best.toml"
    assert main(["optimize", str(bad), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(message, err[0]), err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_a_tolerance_sample_fails_where_any_section_fails(design):
    """The tolerance analysis over the face against a plain loop: each sample's manufactured design (MODEL.md 9,
    its taper and crowning as drawn) written as its own design and analysed over the face, one by one."""
    from hdcad.model.design import TOLERANCE_KEYS
    from hdcad.model.tolerance import analyze_tolerances

    tight = design.with_mesh(replace(MODIFIED, x1=MODIFIED.x1 - 0.003, h2=1.56))  # h2: g8 holds
    result = analyze_tolerances(tight, tight.tolerances, samples=24, seed=5, theta_step_deg=0.05, angular=False)
    s = result.samples
    assert 0 < s.feasible.sum() < len(s.feasible)  # both kinds in the sample
    m, tan_a = design.gear.module, math.tan(design.gear.alpha)
    for i, dev in enumerate(s.deviations * 1e-3):
        d = dict(zip(TOLERANCE_KEYS, dev))
        mesh = replace(
            tight.mesh,
            x1=tight.mesh.x1 + d["fs_tooth_thickness_um"] / (2 * m * tan_a),
            x2=tight.mesh.x2 + d["cs_space_width_um"] / (2 * m * tan_a),
            h1=tight.mesh.h1 + (d["fs_tip_diameter_um"] - d["fs_root_diameter_um"]) / (2 * m),
            h2=tight.mesh.h2 + (d["cs_root_diameter_um"] - d["cs_tip_diameter_um"]) / (2 * m),
            w=tight.mesh.w + d["radial_deformation_um"] / m,
            c=tight.mesh.c + (d["cs_tip_diameter_um"] / 2 - d["fs_root_diameter_um"] / 2 - d["radial_deformation_um"]) / m,
        )
        gear = replace(tight.gear, rim_thickness=tight.gear.rim_thickness + d["fs_root_diameter_um"] / 2)
        alone = analyze(replace(tight, gear=gear).with_mesh(mesh))
        assert bool(s.feasible[i]) == alone["feasible"], i
        assert s.phi_a_deg[i] == pytest.approx(alone["phi_a_face_deg"], abs=1e-9)
        assert s.min_clearance_um[i] == pytest.approx(min(r["g_min_um"] for r in alone["sections"]), abs=1e-6)


@pytest.fixture(scope="module")
def face_run(design):
    from hdcad.model.optimize import optimize

    return optimize(design, seed=3, progress=False)


def test_the_face_optimizer_is_deterministic_per_seed(design, face_run):
    from hdcad.model.optimize import optimize

    again = optimize(design, seed=3, progress=False)
    assert again.mesh == face_run.mesh and again.F == face_run.F and again.evaluations == face_run.evaluations


def test_the_face_optimizer_reaches_the_long_search_from_any_seed(design, face_run):
    """Seeds 3 and 6 within 0.01 of each other and at the best design any search has found on this model,
    F_face 9.382 for case III (a differential evolution started near it; tests/benchmarks/bench_optimizer.py
    --objective face runs one from random starts, which stalls lower), every section meshing and feasible."""
    from hdcad.model.optimize import optimize

    other = optimize(design, seed=6, progress=False)
    assert other.ga_mesh != face_run.ga_mesh
    assert abs(other.F - face_run.F) < 0.01 and face_run.F > 9.37
    report = analyze(design.with_mesh(face_run.mesh))
    assert report["feasible"] and report["phi_a_min_deg"] > 4.0
    assert report["F_face"] == pytest.approx(face_run.F, abs=1e-9)
    assert face_run.objective == "face" and face_run.mesh.taper < 0 and face_run.mesh.crowning < 0


def test_first_order_samples_follow_the_whole_model(design):
    """The face's robust search evaluates a sample to first order in the deviations: against the whole model on
    the same sample, the smallest clearance within 0.1 um and Phi_a,face within 0.3 deg for nearly every sample."""
    from hdcad.model.problem import SearchProblem
    from hdcad.model.robust import FirstOrderSamples
    from hdcad.model.tolerance import evaluate_samples

    tight = design.with_mesh(replace(MODIFIED, x1=MODIFIED.x1 - 0.003, h2=1.56))
    search = SearchProblem(tight)
    deviations = tight.tolerances.sample(400, 11)
    X = tight.mesh.vector()
    exact = evaluate_samples(tight, X, deviations, 0.25, search.sections)
    linear = FirstOrderSamples(search)(tight, X, deviations, 0.25, search.sections)
    assert np.quantile(np.abs(linear.min_clearance_um - exact.min_clearance_um), 0.95) < 0.1
    assert np.quantile(np.abs(linear.phi_a_deg - exact.phi_a_deg), 0.95) < 0.3
    assert np.mean(linear.feasible == exact.feasible) > 0.97
    assert 0.05 < exact.feasible.mean() < 0.95  # the sample straddles the constraints: the comparison means something


def test_the_robust_optimum_over_the_face_meets_its_yield(design):
    """From the face optimum, on the default common sample: the robust design keeps the nominal taper and
    crowning, meets its yield on its own sample and on an independent one of 10,000, and still meshes along the
    face at the delivered quantile."""
    from hdcad.model.robust import robust_optimum

    nominal = Mesh(2.0136, 2.0736, 2.0445, 1.54, 1.035, 0.9, -0.3133, -0.0762)
    result = robust_optimum(design, nominal=nominal)
    # the margin's quantile stands for the count: met on the search's own sample to one sample
    samples = result.settings["search_samples"]
    assert result.search["yield_margin_um"] >= -1e-6
    assert result.search["yield"] >= result.settings["yield_search"] - 1.0 / samples
    assert result.design.mesh.taper == nominal.taper and result.design.mesh.crowning == nominal.crowning
    assert result.check["yield_meets_target"] and result.check["quantile_deg"] > 0.0
    assert result.check["nominal_feasible"] and result.check["nominal_phi_a_deg"] > 2.0
