"""Fast checks of examples/pump_station_outlet: meshes, dimensions, exit position/angles, the _Def.xml, gencase at
dp = 0.02 (once gencase can draw), and the analysis building blocks (crossing counts, void detection)."""

from __future__ import annotations

import importlib.util
import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

ROOT = Path(__file__).resolve().parents[3]
EXAMPLE = ROOT / "examples" / "pump_station_outlet"
DEF_XML = EXAMPLE / "PumpStation_Def.xml"


def _load(name: str):
    if str(EXAMPLE) not in sys.path:
        sys.path.insert(0, str(EXAMPLE))
    spec = importlib.util.spec_from_file_location(name, EXAMPLE / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


mg = _load("make_geometry")
an = _load("analyse")
GEO = mg.Geometry()
LAY = mg.layout(GEO)


@pytest.fixture(scope="module")
def meshes():
    return mg.build_meshes(GEO, 0.005)


# ------------------------------------------------------------------------------------------------------ meshes


def test_meshes_watertight(meshes):
    """Every mesh is a closed, consistently wound volume with positive volume (gencase fills them)."""
    for name, m in meshes.items():
        for body in m.split(only_watertight=False):
            assert body.is_watertight and body.is_winding_consistent, name
            assert body.volume > 0, name
    assert len(meshes["siphon_walls"].split(only_watertight=False)) == 1  # one genus-1 solid
    assert meshes["siphon_walls"].euler_number == 0  # torus-like: a tube closed by two annular end faces


def test_channel_weir_pipe_dimensions():
    """Channel 2.7 x 0.304 x 0.37, weir 0.16 high at the end, 0.125 square pipe 0.8 long (issue text)."""
    dp = 0.005
    t = mg.wall_thickness(GEO, dp)
    b = mg.box_solids(GEO, dp)
    bottom, side_m, side_p, end = (np.array(x) for x in b["channel"])
    assert bottom[1][2] == 0.0 and bottom[0][2] == pytest.approx(-t)
    assert side_p[0][0] - side_m[1][0] == pytest.approx(0.304)  # inner width
    assert side_m[1][2] == pytest.approx(0.37)
    assert end[1][1] == 0.0
    weir = np.array(b["weir"][0])
    assert weir[0][1] - end[1][1] == pytest.approx(2.7)  # channel length to the weir face
    assert weir[1][2] == pytest.approx(0.16)
    pipe = [np.array(x) for x in b["pipe"]]
    assert pipe[1][0][2] - pipe[0][1][2] == pytest.approx(0.125)
    assert pipe[3][0][0] - pipe[2][1][0] == pytest.approx(0.125)
    assert pipe[0][1][1] - pipe[0][0][1] == pytest.approx(0.8)
    # the pipe clears the channel's upstream wall; model envelope 4.3 m with the assumed outfall basin
    assert pipe[0][0][2] > 0.37
    assert LAY.y_flange == pytest.approx(pipe[0][1][1])
    assert GEO.model_length - (GEO.channel_length - LAY.y_pipe_start) == pytest.approx(0.97, abs=0.01)


def test_siphon_sections_and_exit(meshes):
    """Flange bore 0.125 (DN125), rectangle 0.122 x 0.103, exit at y = 1.0 with mid-height 0.17, diffuser opening
    10 deg (horizontal) and 7.4 deg (vertical), all measured on the bore mesh."""
    v = meshes["siphon_bore"].vertices
    y0 = v[np.isclose(v[:, 1], LAY.y_flange)]
    r = np.hypot(y0[:, 0], y0[:, 2] - GEO.pipe_axis_z)
    assert r.max() == pytest.approx(0.0625, abs=1e-9) and r[r > 1e-9].min() == pytest.approx(0.0625, abs=1e-9)
    # down-leg section (horizontal cut): 0.122 across x, 0.103 along y
    dl = v[np.isclose(v[:, 2], LAY.z_downleg_bottom) & (v[:, 1] < LAY.lower_centre[0])]
    assert np.ptp(dl[:, 0]) == pytest.approx(0.122, abs=1e-9)
    assert np.ptp(dl[:, 1]) == pytest.approx(0.103, abs=1e-9)
    ex = v[np.isclose(v[:, 1], v[:, 1].max())]
    assert v[:, 1].max() == pytest.approx(1.0)
    assert (ex[:, 2].max() + ex[:, 2].min()) / 2 == pytest.approx(0.17, abs=1e-9)
    d0 = v[np.isclose(v[:, 1], LAY.y_diffuser_start) & (v[:, 2] < GEO.exit_mid_z + 0.06)
           & (v[:, 2] > GEO.exit_mid_z - 0.06)]
    length = v[:, 1].max() - LAY.y_diffuser_start
    ang_h = 2 * math.degrees(math.atan((np.ptp(ex[:, 0]) - np.ptp(d0[:, 0])) / 2 / length))
    ang_v = 2 * math.degrees(math.atan((np.ptp(ex[:, 2]) - np.ptp(d0[:, 2])) / 2 / length))
    assert ang_h == pytest.approx(10.0, abs=1e-6)
    assert ang_v == pytest.approx(7.4, abs=1e-6)
    # the exit is inside the channel, below its walls' top, above the bottom, clear of the side walls
    w = meshes["siphon_walls"].bounds
    assert w[0][2] > 0 and abs(w[0][0]) < GEO.channel_width / 2 and w[1][2] <= GEO.model_height


def test_walls_follow_dp():
    """The siphon wall is wall_layers*dp thick outside the bore (DBC needs > 2h = 3.46 dp of boundary)."""
    for dp in (0.003, 0.005, 0.01):
        m = mg.siphon_wall_mesh(GEO, dp)
        x = m.vertices[np.isclose(m.vertices[:, 1], 1.0)][:, 0]
        assert np.ptp(x) == pytest.approx(LAY.exit_width + 2 * 4 * dp, abs=1e-9)
        assert mg.wall_thickness(GEO, dp) / dp > 2 * math.sqrt(3)


def test_analytic_inside_matches_mesh(meshes):
    """The analytic bore test (used by the void analysis) has the bore mesh's volume within 1.5 %."""
    h = 0.004
    lo, hi = meshes["siphon_bore"].bounds
    ax = [np.arange(lo[k] + h / 2, hi[k], h) for k in range(3)]
    g = np.stack(np.meshgrid(*ax, indexing="ij"), -1).reshape(-1, 3)
    vol = mg.siphon_bore_contains(GEO, g).sum() * h ** 3
    assert vol == pytest.approx(meshes["siphon_bore"].volume, rel=0.015)
    c = np.array([[0.0, LAY.crest_centre[0] + 0.15 * math.cos(0.7), LAY.crest_centre[1] + 0.15 * math.sin(0.7)]])
    assert mg.elbow_contains(GEO, c)[0]
    out = np.array([[0.0, LAY.crest_centre[0] + 0.21 * math.cos(0.7), LAY.crest_centre[1] + 0.21 * math.sin(0.7)]])
    assert not mg.elbow_contains(GEO, out)[0]
    assert not mg.elbow_contains(GEO, c + [0.07, 0.0, 0.0])[0]


def test_bad_parameters_raise():
    with pytest.raises(mg.GeometryError, match="down-leg"):
        mg.layout(mg.Geometry(crest_bend_radius=0.3))
    with pytest.raises(mg.GeometryError, match="dp"):
        mg.wall_thickness(GEO, 0.0)


def test_particle_estimate_near_two_million():
    """dp = 5 mm gives the issue's ~2 M particles (1.9 M from volumes)."""
    e = mg.estimate_particles(GEO, 0.005)
    assert 1.6e6 < e["total"] < 2.4e6
    assert mg.estimate_particles(GEO, 0.01)["total"] < e["total"] / 4


def test_write_meshes(tmp_path, meshes):
    paths = mg.write_meshes({"weir": meshes["weir"]}, tmp_path / "g")
    import trimesh

    m = trimesh.load(paths[0])
    assert m.is_watertight and len(m.faces) == 12


# ------------------------------------------------------------------------------------------------------ _Def.xml


def _vars(root) -> dict[str, float]:
    out = {}
    for e in root.iter("newvarcte"):
        for k, v in e.attrib.items():
            if not k.startswith("_"):
                out[k] = float(v)
    return out


def test_def_xml_matches_geometry():
    """The Def.xml parses with lxml and its geometry variables are make_geometry's values."""
    root = etree.parse(str(DEF_XML)).getroot()
    v = _vars(root)
    assert v["ChannelLength"] == GEO.channel_length and v["ChannelWidth"] == GEO.channel_width
    assert v["ChannelHeight"] == GEO.channel_height and v["WeirHeight"] == GEO.weir_height
    assert v["PipeLength"] == GEO.pipe_length and v["PipeSide"] == GEO.pipe_side
    assert v["PipeAxisZ"] == GEO.pipe_axis_z and v["WallLayers"] == GEO.wall_layers
    assert v["PipeStartY"] == pytest.approx(LAY.y_pipe_start, abs=1e-12)
    assert v["FlangeY"] == pytest.approx(LAY.y_flange, abs=1e-12)
    assert v["ExitY"] == GEO.exit_y
    assert v["InletLayers"] == mg.INLET_LAYERS
    assert int(root.find(".//inoutzone/layers").get("value")) == mg.INLET_LAYERS
    assert root.find(".//drawfilestl").get("file") == "geometry/siphon_walls.stl"


def test_def_xml_numerics():
    """The study's final variant: Wendland, Verlet, coefh 1, alpha 0.1, Molteni, no shifting, coefsound 20, DBC,
    20 s; a flowvelocity inlet in l/s in the pipe."""
    root = etree.parse(str(DEF_XML)).getroot()
    p = {e.get("key"): e.get("value") for e in root.iter("parameter")}
    assert (p["Kernel"], p["StepAlgorithm"], p["ViscoTreatment"], p["Visco"]) == ("2", "1", "1", "0.1")
    assert (p["DensityDT"], p["Shifting"], p["Boundary"], p["TimeMax"]) == ("1", "0", "1", "20")
    assert root.find(".//constantsdef/coefh").get("value") == "1.0"
    assert root.find(".//constantsdef/coefsound").get("value") == "20"
    z = root.find(".//inout/inoutzone")
    fv = z.find("imposevelocity/flowvelocity")
    assert fv.get("units") == "l/s" and fv.get("active") == "true"
    assert z.find("imposevelocity/velocity").get("v") == "#FlowLps" and _vars(root)["FlowLps"] == 17.2
    assert [float(z.find("zone3d/box/direction").get(k)) for k in "xyz"] == [0, 1, 0]  # +y, into the pipe


def test_def_xml_inout_parses():
    """formats.inoutxml reads the zone: one inlet, particles shape, flow 17.2 l/s, extrapolated density."""
    inoutxml = pytest.importorskip("formats.inoutxml")
    root = etree.parse(str(DEF_XML)).getroot()

    def num(elem, attr):  # the Def.xml's expressions (Case.xml holds numbers; gencase evaluates them)
        txt = elem.get(attr)
        return {"#FlowLps": 17.2}.get(txt, 0.01 if txt.startswith("#") else float(txt))

    d = inoutxml.parse_inout(root.find(".//special/inout"), file=DEF_XML, dim=3, num=num)
    assert len(d.zones) == 1
    zone = d.zones[0]
    assert zone.layers == mg.INLET_LAYERS and zone.refilling == 0 and zone.inputtreatment == 1
    assert zone.velocity.flow is not None


# ------------------------------------------------------------------------------------------------------ gencase


def test_gencase_generates_dp002(tmp_path):
    """gencase builds the case at dp = 0.02 with plausible counts (volume estimate +-35 %) and the inlet plane."""
    pytest.importorskip("gencase")
    case = tmp_path / "case"
    case.mkdir()
    shutil.copy(DEF_XML, case / DEF_XML.name)
    mg.write_meshes(mg.build_meshes(GEO, 0.02), case / "geometry")
    try:
        from gencase.cli import main as gencase_main
    except ImportError as e:  # pragma: no cover - depends on the gencase package state
        pytest.skip(f"gencase CLI not importable: {e}")
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = gencase_main([str(case / "PumpStation_Def"), str(case / "out" / "PumpStation"), "-dp:0.02"])
    if rc != 0 and "not available yet" in err.getvalue():
        pytest.skip(f"gencase stage missing: {err.getvalue().strip()}")
    assert rc == 0, err.getvalue()
    from formats.casexml import read_case_xml

    cx = read_case_xml(case / "out" / "PumpStation.xml")
    est = mg.estimate_particles(GEO, 0.02)
    blocks = {b.mk: b.count for b in cx.particles.blocks}
    nfluid = sum(c for mk, c in blocks.items() if mk < 10)
    nbound = sum(c for mk, c in blocks.items() if mk >= 10)
    assert set(blocks) == {1, 2, 10, 11, 12, 13}
    assert est["fluid"] * 0.65 < nfluid < est["fluid"] * 1.35
    assert est["bound"] * 0.65 < nbound < est["bound"] * 1.35
    _check_inlet_points(case / "out" / "PumpStation", 0.02)


def _check_inlet_points(base: Path, dp: float) -> None:
    """The inlet zone's first layer (from Case.xml, expressions evaluated by gencase) is the lattice plane of the
    pipe bore: every point is a lattice node, no particle of the case sits there, the nearest boundary particle is
    one dp away (DualSPHysics errors below 0.7 dp) and the first fluid layer is one dp downstream."""
    from formats.inoutxml import parse_inout, zone_geometry
    from formats.partdata import read_case_bi4

    root = etree.parse(str(base.with_suffix(".xml"))).getroot()
    d = parse_inout(root.find("execution/special/inout"), file=base.with_suffix(".xml"), dim=3)
    geo = zone_geometry(d.zones[0], dp, 3)
    pts = geo.points
    assert np.allclose(pts / dp, np.round(pts / dp), atol=1e-6)  # on the lattice (pointmin is a multiple of dp)
    assert len(pts) == 25  # 5 x 5 bore nodes at dp 0.02 (the walls take +-0.06 in x, 0.46/0.58 in z)
    info, part = read_case_bi4(base.with_suffix(".bi4"))
    near = part.pos[np.linalg.norm(part.pos - pts.mean(0), axis=1) < 0.2]
    nid = part.idp[np.linalg.norm(part.pos - pts.mean(0), axis=1) < 0.2]
    dist = np.linalg.norm(near[None, :, :] - pts[:, None, :], axis=2)
    bound = nid < info.nbound
    assert dist[:, bound].min() == pytest.approx(dp, rel=1e-6)
    assert dist[:, ~bound].min() == pytest.approx(dp, rel=1e-6)
    assert np.all(near[~bound][:, 1] > pts[0, 1])  # no initial fluid upstream of the inlet plane


# ------------------------------------------------------------------------------------------------------ analysis


def test_count_crossings_signed():
    ids0 = np.array([1, 2, 3, 4, 5])
    y0 = np.array([0.0, 0.5, 1.5, 0.9, 2.0])
    ids1 = np.array([1, 2, 3, 6])
    y1 = np.array([1.2, 0.7, 0.8, 0.0])
    c = an.count_crossings(ids0, y0, ids1, y1, 1.0, np.column_stack([np.zeros(5), y0, np.zeros(5)]))
    assert (c.forward, c.backward, c.net) == (1, 1, 0)
    assert c.vanished_ids.tolist() == [4, 5] and c.vanished_pos[:, 1].tolist() == [0.9, 2.0]
    # a particle created after the first PART and already past the plane crossed it forwards
    c = an.count_crossings(ids0, y0, np.append(ids1, 7), np.append(y1, 1.1), 1.0)
    assert (c.forward, c.backward, c.net) == (2, 1, 1)


def test_label_components():
    m = np.zeros((6, 5, 4), bool)
    m[0:2, 0:2, 0:2] = True  # 8 cells
    m[4:6, 3:5, 1:4] = True  # 12 cells
    m[5, 0, 3] = True  # 1 cell, touches nothing (wrap-around must not join it to [0, ...])
    m[0, 0, 3] = True  # would join the first block only through the wrapped z axis
    lab, n = an.label_components(m)
    assert n == 4
    sizes = sorted(np.bincount(lab[m]).tolist())
    assert sizes == [1, 1, 8, 12]


def test_elbow_void_detects_hole():
    """A lattice-filled elbow has no void; removing a 3 cm ball at the crest gives one void of about the ball
    shrunk by the 1.5 dp coverage radius (+-40 %: lattice discreteness at 7 cells across)."""
    dp = 0.005
    grid = an.region_grid(GEO, dp)
    ev = an.elbow_void(GEO, dp, grid, grid=grid)
    assert ev.void_cells == 0 and ev.largest_cells == 0
    yc, zc = LAY.crest_centre
    centre = np.array([0.0, yc + 0.15 * math.cos(0.8), zc + 0.15 * math.sin(0.8)])
    rh = 0.03
    keep = np.linalg.norm(grid - centre, axis=1) > rh
    ev = an.elbow_void(GEO, dp, grid[keep], grid=grid)
    expect = 4 / 3 * math.pi * (rh - 1.5 * dp) ** 3
    assert ev.largest_volume == pytest.approx(expect, rel=0.4)
    assert np.allclose(ev.largest_centre, centre, atol=dp)
    # a second, smaller hole elsewhere: the largest stays the first one
    c2 = np.array([0.0, yc + 0.15 * math.cos(0.2), zc + 0.15 * math.sin(0.2)])
    keep2 = keep & (np.linalg.norm(grid - c2, axis=1) > 0.02)
    ev2 = an.elbow_void(GEO, dp, grid[keep2], grid=grid)
    assert ev2.largest_cells == ev.largest_cells and ev2.void_cells > ev.void_cells


def test_analyse_synthetic_run(tmp_path):
    """analyse() on hand-made Part files: the counted flows and the mass-balance identity are exact."""
    pd = pytest.importorskip("formats.partdata")
    dp = 0.01
    data = tmp_path / "run" / "data"
    data.mkdir(parents=True)
    y_plane = an.inlet_plane_y(tmp_path / "run", "PumpStation", GEO, dp)  # no Case.xml: the Def.xml formula
    assert y_plane == pytest.approx(LAY.y_pipe_start + 7.5 * dp)
    nb = 10
    info = pd.CaseInfo(case_np=nb + 8, case_nfixed=nb, case_nfluid=8, dp=dp, massfluid=1000 * dp ** 3, rhop0=1000)
    # fluid ids 10..17; 4 particles move in the pipe through the inlet plane; 2 leave over the weir; 1 is lost
    y_w = GEO.channel_length + mg.wall_thickness(GEO, dp)
    steps = [
        {10: y_plane - 0.01, 11: y_plane - 0.02, 12: y_plane + 0.2, 13: y_plane + 0.3, 14: 2.69, 15: 2.70, 16: 1.5,
         17: 1.8},
        {10: y_plane + 0.01, 11: y_plane - 0.005, 12: y_plane + 0.25, 13: y_plane + 0.35, 14: y_w + 0.01, 15: 2.705,
         17: 1.8},
        {10: y_plane + 0.02, 11: y_plane + 0.01, 12: y_plane + 0.3, 13: y_plane + 0.4, 17: 1.8, 18: y_plane - 0.03},
    ]
    for k, st in enumerate(steps):
        ids = np.array(list(range(nb)) + sorted(st), dtype=np.uint32)
        pos = np.zeros((len(ids), 3))
        pos[nb:, 1] = [st[i] for i in sorted(st)]
        pos[nb:, 2] = 0.1
        part = pd.PartData(cpart=k, time_step=0.1 * k, idp=ids, pos=pos,
                           vel=np.zeros((len(ids), 3), np.float32), rhop=np.full(len(ids), 1000, np.float32))
        pd.write_part(data / f"Part_{k:04d}.bi4", info, part)
    res = an.analyse(tmp_path / "run", flow_lps=1.0, tavg=0.2)
    rows = res["rows"]
    assert [r["n_domain"] for r in rows] == [6, 5, 5]
    assert rows[1]["cum_in"] == 1 and rows[2]["cum_in"] == 2
    assert rows[1]["cum_out"] == 1 and rows[2]["cum_out"] == 2  # 14 crosses the face, 15 vanishes on the crest
    assert rows[1]["cum_lost"] == 1  # 16 vanished in the channel
    assert all(r["balance_residual"] == 0 for r in rows)
    assert rows[2]["q_in_ls"] == pytest.approx(1 * dp ** 3 / 0.1 * 1e3)
    assert res["summary"]["mass_lost_kg"] == pytest.approx(1000 * dp ** 3)
