"""SolverConfig from Case.xml: defaults, overrides, derived constants and clear errors for unsupported options."""

from __future__ import annotations

import math

import pytest
from solver_cases import tank_case

from formats.errors import ConfigError
from solver.config import load_case, load_config


@pytest.fixture(scope="module")
def val2d(vectors):
    try:
        return load_case(vectors / "CaseDambreakVal2D" / "CaseDambreakVal2D")
    except ImportError as e:  # pragma: no cover - formats not installed
        pytest.skip(f"cannot read the vectors: {e}")


def test_vectors_case(val2d):
    case, _, _ = val2d
    cfg = load_config(case)
    assert cfg.dim == 2 and cfg.step_algorithm == 1 and cfg.verlet_steps == 40 and cfg.kernel == 2
    assert cfg.visco == 0.02 and cfg.density_dt == 2 and cfg.density_dt_value == 0.1
    assert cfg.time_max == 2.0 and cfg.time_out == 0.01
    assert cfg.particles.nfixed == 1001 and cfg.particles.nfluid == 20000
    c = cfg.constants
    assert c.cs0 == pytest.approx(math.sqrt(7 * 1115537.1429 / 1000))
    assert cfg.dt_ini == pytest.approx(c.h / c.cs0) and cfg.dt_min == pytest.approx(0.05 * c.h / c.cs0)
    assert cfg.domain.posmax[2].percent and cfg.domain.posmax[2].value == 50.0
    assert cfg.state_options() == {"verlet"}


def test_overrides_win(val2d):
    case, _, _ = val2d
    cfg = load_config(case, {"ViscoTreatment": "3", "Visco": "1e-6", "StepAlgorithm": "2", "cflnumber": "0.1",
                             "DensityDT": "0", "Shifting": "2"})
    assert cfg.visco_treatment == 3 and cfg.visco == 1e-6 and cfg.step_algorithm == 2
    assert cfg.constants.cflnumber == 0.1 and cfg.density_dt_value == 0.0
    assert cfg.state_options() == {"symplectic", "shifting"}


@pytest.mark.parametrize("key, value, match", [
    ("Boundary", "2", "mDBC.*not supported yet"),
    ("Shifting", "4", "advanced shifting.*not supported yet"),
    ("DtFixedFile", "dt.csv", "DtFixedFile.*not supported yet"),
    ("ViscoTime", "visco.csv", "ViscoTime.*not supported yet"),
    ("XPeriodicIncZ", "0.1", "non-zero offset"),
    ("Kernel", "3", "Kernel=3 is not valid"),
    ("VerletSteps", "x", "expected an integer"),
    ("CellMode", "quarter", "expected one of full, 2h, half, h"),
])
def test_errors_name_the_option(key, value, match):
    with pytest.raises(ConfigError, match=match):
        tank_case(params={key: value})


def test_cell_mode_half_halves_the_cell():
    full, _ = tank_case()
    half, _ = tank_case(params={"CellMode": "half"})
    assert full.cell_div == 1 and half.cell_div == 2
    assert half.scell == pytest.approx(full.scell / 2) == pytest.approx(full.constants.h)
    assert half.mov_limit == pytest.approx(0.9 * full.constants.h)  # MovLimit = 0.9 Scell (sph-core.md 2)


def test_defaults_of_unsupported_keys_accepted():
    """Known keys we do not implement are fine at their default value (e.g. copied from the template)."""
    cfg, _ = tank_case(params={"DtFixedFile": "NONE", "IncZ": "0", "RigidAlgorithm": "1", "PartsOutMax": "1"})
    assert any("PartsOutMax" in w for w in cfg.warnings)


def test_legacy_and_periodic_keys():
    cfg, _ = tank_case(params={"DeltaSPH": "0.05"})
    assert cfg.density_dt == 1 and cfg.density_dt_value == 0.05
    cfg, _ = tank_case(params={"XPeriodicIncZ": "0"})  # presence (not value) activates periodicity
    assert cfg.periodic.x and not cfg.periodic.z
    cfg, _ = tank_case(dim=3, nx=4, nz=3, ny=3, params={"XYPeriodic": "0"})
    assert cfg.periodic.x and cfg.periodic.y and not cfg.periodic.z
    with pytest.raises(ConfigError, match="required parameter Visco"):
        tank_case(params={"Visco": None})


def test_special_sections(val2d):
    """Output-only <special> sections (gauges in Val2D) warn; physics-changing ones are refused by name."""
    from lxml import etree

    case, _, _ = val2d
    cfg = load_config(case)
    assert any("gauges" in w for w in cfg.warnings)
    case.special.append(etree.Element("damping"))
    try:
        with pytest.raises(ConfigError, match="damping"):
            load_config(case)
    finally:
        case.special.remove(case.special[-1])
