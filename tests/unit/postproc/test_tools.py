"""The post-processing CLIs with DualSPHysics's command lines, on synthetic data with analytic fields."""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np
import pytest
from synth import CENTRE, OMEGA, uniform, write_case

from postproc.tools import boundaryvtk, flowtool, measuretool, part2hdf5, partvtk, partvtkout, velplanes
from postproc.write_csv import read_measure_csv, read_table_csv


def test_partvtk_dambreak_line_vtk_and_csv(uni3d, tmp_path: Path, capsys) -> None:
    """partvtk -dirdata D -savevtk F -onlytype:-all,+fluid: one VTK per PART that meshio reads back."""
    d, info = uni3d
    out = tmp_path / "particles"
    assert partvtk.main(["-dirdata", str(d), "-savevtk", str(out / "PartFluid"), "-onlytype:-all,+fluid",
                         "-savecsv", str(out / "csv" / "PartBound"), "-onlytype:-all,+bound", "-vars:+mk,+vel.m"]) == 0
    assert "Finished execution (code=0)." in capsys.readouterr().out
    assert sorted(p.name for p in out.glob("*.vtk")) == [f"PartFluid_000{i}.vtk" for i in range(3)]
    m = meshio.read(out / "PartFluid_0001.vtk")
    assert len(m.points) == info["nfluid"]
    assert set(m.point_data) == {"Idp", "Vel", "Rhop", "Press", "Type"}
    assert np.allclose(m.point_data["Vel"], [1.0, 0.5, -0.25]) and set(m.point_data["Type"]) == {3}
    header, rows = read_table_csv(out / "csv" / "PartBound_0002.csv", skip=2)
    assert header == ["Pos.x [m]", "Pos.y [m]", "Pos.z [m]", "Idp", "Vel.x [m/s]", "Vel.y [m/s]", "Vel.z [m/s]",
                      "Vel.m [m/s]", "Rhop [kg/m^3]", "Press [Pa]", "Type", "Mk"]
    assert len(rows) == info["nbound"] and {r[-1] for r in rows} == {"10"} and {r[-2] for r in rows} == {"0"}


def test_partvtk_errors_exit_codes(uni3d, tmp_path: Path, capsys) -> None:
    """Unknown option -> 2 with the nearest name; missing data -> 1; unsupported variable named; nothing written."""
    d, _ = uni3d
    assert partvtk.main(["-dirdata", str(d), "-savevkt", "x"]) == 2
    assert "did you mean -savevtk?" in capsys.readouterr().err
    assert partvtk.main(["-dirdata", str(tmp_path / "none"), "-savevtk", str(tmp_path / "o" / "P")]) == 1
    assert "data folder not found" in capsys.readouterr().err
    assert partvtk.main(["-dirdata", str(d), "-savevtk", str(tmp_path / "o2" / "P"), "-vars:+ace"]) == 2
    assert "'ace' is not supported yet" in capsys.readouterr().err
    assert not (tmp_path / "o2").exists()
    assert partvtk.main(["-h"]) == 0 and "-onlytype:<values>" in capsys.readouterr().out


def test_measuretool_rotating_field(rot3d, tmp_path: Path) -> None:
    """Velocity of a solid-body rotation at interior points within 1 % of omega*r; CSV layout parses back.

    Shepard-corrected interpolation of a linear field on a lattice is exact up to the first kernel moment of
    off-lattice points (~1e-4 relative), so 1 % leaves ample room.
    """
    d, _ = rot3d
    pts_file = tmp_path / "pts.txt"
    pts_file.write_text("POINTS\n0.2 0.3 0.2\n0.27 0.13 0.11 # comment\nPOINTSLIST\n0.1 0.2 0.2\n0.05 0 0\n3 1 1\n")
    out = tmp_path / "mt"
    assert measuretool.main(["-dirdata", str(d), "-points", str(pts_file), "-onlytype:-all,+fluid",
                             "-vars:-all,+vel.x,+vel.m,+press,+kcorr", "-savevtk", str(out / "Pts"),
                             "-savecsv", str(out / "_Pts")]) == 0
    pts, header, data = read_measure_csv(out / "_Pts_Vel.x.csv")
    assert pts.shape == (5, 3) and np.allclose(pts[1], [0.27, 0.13, 0.11])
    assert header[:3] == ["Part", "Time [s]", "Vel.x_0 [m/s]"] and data[:, 0].tolist() == [0, 1, 2]
    want_x = -OMEGA * (pts[:, 1] - CENTRE[1])
    want_m = OMEGA * np.hypot(pts[:, 0] - CENTRE[0], pts[:, 1] - CENTRE[1])
    assert np.allclose(data[:, 2:], want_x, atol=0.01 * OMEGA * 0.2)
    _, _, dm = read_measure_csv(out / "_Pts_Vel.m.csv")
    assert np.allclose(dm[:, 2:], want_m, atol=0.01 * OMEGA * 0.2)
    _, hp, dpress = read_measure_csv(out / "_Pts_Press.csv")
    assert hp[2] == "Press_0 [Pa]" and np.allclose(dpress[:, 2:], 0.0, atol=1e-6)
    _, _, dk = read_measure_csv(out / "_Pts_Kcorr.csv")
    assert np.all(np.abs(dk[:, 2:] - 1.0) < 0.01)
    m = meshio.read(out / "Pts_0002.vtk")
    assert len(m.points) == 5 and {"Vel.x", "Vel.m", "Press", "Kcorr"} <= set(m.point_data)


def test_measuretool_free_surface_dummy_and_elevation(uni3d, tmp_path: Path) -> None:
    """-kcusedummy:0 keeps the raw (reduced) value above the surface; -elevation finds the top z = 0.4 m.

    The fluid occupies z in [0, 0.4]; the kernel sum drops to 0.5 at the free surface, so the interpolated
    elevation lies within dp/2 of 0.4 m.
    """
    d, _ = uni3d
    out = tmp_path / "mt"
    args = ["-dirdata", str(d), "-pointsdef:pt=0.2:0.2:0.2,pt=0.2:0.2:0.45", "-onlytype:-all,+fluid",
            "-vars:-all,+vel.x,+kcorr", "-kcusedummy:0", "-kclimit:0.5", "-savecsv", str(out / "_A")]
    assert measuretool.main(args) == 0
    _, _, vx = read_measure_csv(out / "_A_Vel.x.csv")
    _, _, kc = read_measure_csv(out / "_A_Kcorr.csv")
    assert vx[0, 2] == pytest.approx(1.0, abs=1e-6) and kc[0, 3] < 0.5
    assert vx[0, 3] == pytest.approx(kc[0, 3] * 1.0, rel=1e-4)
    assert measuretool.main(["-dirdata", str(d), "-pointsdef:ptels[x=0.2:0:0.2,y=0.2:0:0.2,z=0:0.01:0.6]",
                             "-onlytype:-all,+fluid", "-elevation", "-savecsv", str(out / "_E")]) == 0
    _, header, e = read_measure_csv(out / "_E_Elevation.csv")
    assert header[2] == "Elevation_0 [m]" and np.all(np.abs(e[:, 2] - 0.4) < 0.02)


def test_flowtool_translation_counts_and_flow(tmp_path: Path) -> None:
    """Fluid moving at 1 m/s in +x through a box: Nok/Input/Output per PART and flow = count dp^3 / dt.

    Each PART (dt = 0.1 s) the block moves 0.1 m = 2.5 dp; the expected counts come from the lattice x-slabs
    (25 particles each) whose x lies in the box [0.51, 0.69] m.
    """
    d = tmp_path / "data"
    dp = 0.04
    times = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
    write_case(d, lambda p, t: np.tile([1.0, 0, 0], (len(p), 1)), dp=dp, times=times,
               fluid_box=((0, 0, 0), (0.4, 0.2, 0.2)), pos_fn=lambda p, t: p + [t, 0, 0])
    boxes = tmp_path / "boxes.txt"
    boxes.write_text("some text\nBOX @Gate\n0.51 0.3 -0.1\n0.51 -0.1 -0.1\n0.69 -0.1 -0.1\n0.69 0.3 -0.1\n"
                     "0.51 0.3 0.3\n0.51 -0.1 0.3\n0.69 -0.1 0.3\n0.69 0.3 0.3\n")
    out = tmp_path / "flow"
    assert flowtool.main(["-dirdata", str(d), "-fileboxes", str(boxes), "-savecsv", str(out / "_ResultFlow.csv"),
                          "-savevtk", str(out / "Boxes.vtk"), "-units:1"]) == 0
    header, rows = read_table_csv(out / "_ResultFlow.csv")
    assert header[:7] == ["Part", "Time [s]", "Nok_Gate", "Nout_Gate", "Input_Gate", "Output_Gate",
                          "InVel_Gate [m/s]"]
    assert header[8] == "InFlow_Gate [l/s]" and header[10] == "OutFlow_Gate [l/s]"
    col = {h: i for i, h in enumerate(header)}
    x0 = np.arange(0.02, 0.4, dp)
    slabs = [set(np.nonzero((x0 + t >= 0.51) & (x0 + t <= 0.69))[0]) for t in times]
    nok = [25 * len(s) for s in slabs]
    inp = [0] + [25 * len(slabs[k] - slabs[k - 1]) for k in range(1, len(times))]
    outp = [0] + [25 * len(slabs[k - 1] - slabs[k]) for k in range(1, len(times))]
    assert [int(r[col["Nok_Gate"]]) for r in rows] == nok
    assert [int(r[col["Input_Gate"]]) for r in rows] == inp and sum(inp) > 0
    assert [int(r[col["Output_Gate"]]) for r in rows] == outp and sum(outp) > 0
    flows = [float(r[col["InFlow_Gate [l/s]"]]) for r in rows]
    assert flows == pytest.approx([n * dp**3 / 0.1 * 1e3 for n in inp], rel=1e-6)
    k = int(np.argmax(inp))
    assert float(rows[k][col["InVel_Gate [m/s]"]]) == pytest.approx(1.0)
    m = meshio.read(out / "Boxes_0004.vtk")
    assert int((m.point_data["Zone"] == 1).sum()) == nok[4]


def test_partvtkout_excluded_and_resume(tmp_path: Path) -> None:
    """-SaveResume (case-insensitive) lists excluded particles per PART; VTKs accumulate them."""
    d = tmp_path / "data"
    info = write_case(d, uniform, dp=0.04, excluded={1: [300, 301, 302], 2: [400]})
    out = tmp_path / "p"
    assert partvtkout.main(["-dirdata", str(d), "-savevtk", str(out / "PartFluidOut"), "-SaveResume",
                            str(out / "_ResumeFluidOut")]) == 0
    header, rows = read_table_csv(out / "_ResumeFluidOut.csv")
    assert header[:3] == ["Part", "Time [s]", "PartsOut"] and [r[2] for r in rows] == ["0", "3", "1"]
    assert rows[-1][-1] == "4"
    assert len(meshio.read(out / "PartFluidOut_0002.vtk").points) == 4
    assert info["nfluid"] > 0


def test_velplanes_averages_plots_and_compare(rot3d, tmp_path: Path, capsys) -> None:
    """z-plane of a solid-body rotation: M = omega r at each node (within 1 % of omega*0.2); mean and max per plane;
    CSV parses back; PNG written; comparison reports the relative error of a deliberately 10 % high measurement."""
    d, _ = rot3d
    meas = tmp_path / "piv.csv"
    meas.write_text("plane;x;y;z;value\nz=0.2;0.3;0.2;0.2;0.22\nz=0.2;0.2;0.25;0.2;0.1\n")
    out = tmp_path / "vp"
    assert velplanes.main(["-dirdata", str(d), "-plane:z:0.2:0.1:0.3:0.1:0.3", "-gridsize:0.02", "-tlast:0.15",
                           "-savecsv", str(out / "Planes"), "-saveplot", str(out / "Planes"),
                           "-compare", str(meas)]) == 0
    text = capsys.readouterr().out
    assert "rel.err" in text and "z=0.2" in text
    header, rows = read_table_csv(out / "Planes_z0.2.csv", skip=4)
    assert header == ["x [m]", "y [m]", "Vel.x [m/s]", "Vel.y [m/s]", "Vel.z [m/s]", "M [m/s]", "WetParts"]
    a = np.array([[float(v) for v in r] for r in rows])
    want = OMEGA * np.hypot(a[:, 0] - CENTRE[0], a[:, 1] - CENTRE[1])
    assert len(a) == 121 and np.allclose(a[:, 5], want, atol=0.01 * OMEGA * 0.2)
    assert set(a[:, 6]) == {2.0}  # t = 0.1 and 0.2 are in the last 0.15 s
    sh, srows = read_table_csv(out / "Planes_Summary.csv")
    assert float(srows[0][sh.index("MaxM [m/s]")]) == pytest.approx(OMEGA * np.hypot(0.1, 0.1), rel=0.01)
    assert float(srows[0][sh.index("MeanM [m/s]")]) == pytest.approx(want.mean(), rel=0.01)
    assert (out / "Planes_z0.2.png").stat().st_size > 10_000
    ch, crows = read_table_csv(out / "Planes_Compare.csv", skip=2)
    rel = [float(r[ch.index("RelError")]) for r in crows]
    assert rel[0] == pytest.approx(0.2 / 0.22 - 1, abs=0.01) and rel[1] == pytest.approx(0.0, abs=0.01)


def test_velplanes_rejects_bad_plane(rot3d, tmp_path: Path, capsys) -> None:
    d, _ = rot3d
    assert velplanes.main(["-dirdata", str(d), "-plane:w:0.2", "-savecsv", str(tmp_path / "P")]) == 2
    assert "axis must be x, y or z" in capsys.readouterr().err


def test_part2hdf5_roundtrip(uni3d, tmp_path: Path) -> None:
    """The HDF5 export holds every selected PART with units and the case constants."""
    h5py = pytest.importorskip("h5py")
    d, info = uni3d
    f = tmp_path / "x" / "fluid.h5"
    assert part2hdf5.main(["-dirdata", str(d), "-onlytype:-all,+fluid", "-first:1", "-savehdf5", str(f)]) == 0
    with h5py.File(f) as h:
        assert list(h["parts"]) == ["Part_0001", "Part_0002"] and h.attrs["dp"] == pytest.approx(0.04)
        g = h["parts/Part_0002"]
        assert g["vel"].shape == (info["nfluid"], 3) and g["vel"].attrs["units"] == "m/s"
        assert np.allclose(g["vel"][:], [1.0, 0.5, -0.25]) and h["times"][:].tolist() == pytest.approx([0.1, 0.2])


def test_boundaryvtk_load_filter_save(tmp_path: Path) -> None:
    """-loadvtk + -loadstl:<mk>, -onlymk after an output filters that output."""
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1]], float)
    meshio.Mesh(pts, [("quad", np.array([[0, 1, 2, 3]]))], cell_data={"Mk": [np.array([10])]}).write(
        tmp_path / "a.vtk")
    meshio.Mesh(pts, [("triangle", np.array([[0, 1, 4]]))]).write(tmp_path / "b.stl")
    out = tmp_path / "o"
    assert boundaryvtk.main(["-loadvtk", str(tmp_path / "a.vtk"), "-loadstl:20", str(tmp_path / "b.stl"),
                             "-savevtkdata", str(out / "all"), "-savevtk", str(out / "mk20.vtk"), "-onlymk:20"]) == 0
    m = meshio.read(out / "all.vtk")
    assert sorted(m.cell_data["Mk"][0].tolist()) == [10, 10, 20]
    assert meshio.read(out / "mk20.vtk").cell_data["Mk"][0].tolist() == [20]


def test_truncated_part_mid_series_rolls_back(uni3d, tmp_path: Path, capsys) -> None:
    """A truncated Part file in the series: exit 1, one-line error naming the file, no half-filled output folder."""
    d, _ = uni3d
    f = d / "Part_0002.bi4"
    f.write_bytes(f.read_bytes()[:1000])
    out = tmp_path / "new" / "particles"
    assert partvtk.main(["-dirdata", str(d), "-savevtk", str(out / "PartFluid")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Part_0002.bi4" in err[0] and "Traceback" not in err[0]
    assert not (tmp_path / "new").exists()


def test_partvtk_vorticity(rot3d, tmp_path: Path) -> None:
    """-vars:+vor writes Vor = (0, 0, 2 omega) inside the rotating fluid (within 1 %; free-surface particles
    under-estimate it because their support is truncated, so only interior particles are checked)."""
    d, _ = rot3d
    assert partvtk.main(["-dirdata", str(d), "-last:0", "-savevtk", str(tmp_path / "P"), "-onlytype:-all,+fluid",
                         "-vars:-all,+vor"]) == 0
    m = meshio.read(tmp_path / "P_0000.vtk")
    inner = np.all((m.points > 0.08) & (m.points < 0.32), axis=1)
    assert inner.sum() > 100 and np.allclose(m.point_data["Vor"][inner, 2], 2 * OMEGA, rtol=0.01)
