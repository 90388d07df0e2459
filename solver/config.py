"""SolverConfig: the validated run configuration from Case.xml ``<constants>`` + ``<parameters>`` + CLI overrides.

Everything the engine needs is resolved here once (defaults of case-xml.md section 5, derived constants of
sph-core.md section 0, option classes chosen by dict lookup), so the time loop never re-reads XML or re-checks
values. Overrides use the XML parameter key names (``{"ViscoTreatment": "1", "Visco": "0.1"}``) plus
``cflnumber`` (``-cfl``) and ``CellMode`` (``-cellmode``); a later source wins over an earlier one.
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from formats.errors import CaseError, ConfigError, where

from .physics.boundary import BOUNDARY
from .physics.ddt import DDT
from .physics.shifting import SHIFTING
from .physics.smoothing import SMOOTHING
from .physics.viscosity import VISCOSITY

try:  # formats.casexml / partdata are written in parallel; load_case needs them, load_config does not
    from formats import casexml as _casexml
except ImportError:  # pragma: no cover - only while formats.casexml does not exist yet
    _casexml = None
try:
    from formats import partdata as _partdata
except ImportError:  # pragma: no cover
    _partdata = None

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Constants:
    """Case.xml ``<constants>`` (SI) and the solver-side derived values (sph-core.md section 0)."""

    dim: int
    posy2d: float
    gravity: tuple[float, float, float]
    cflnumber: float
    gamma: float
    rho0: float
    dp: float
    h: float
    b: float
    massbound: float
    massfluid: float

    def __post_init__(self) -> None:
        for name in ("gamma", "rho0", "dp", "h", "massbound", "massfluid"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise CaseError(f"<constants> <{name}>: value {v!r} must be a positive number")
        if self.b == 0:
            raise CaseError("<constants> <b>: Constant 'b' cannot be zero (no fluid particles or hswl = 0?)")
        if not (0 < self.cflnumber <= 1):
            raise CaseError(f"<constants> <cflnumber>: value {self.cflnumber!r} must be > 0 and <= 1")

    @property
    def cs0(self) -> float:
        """Reference speed of sound sqrt(gamma B / rho0) [m/s] (double, as DualSPHysics)."""
        return math.sqrt(self.gamma * self.b / self.rho0)

    @property
    def kernel_size(self) -> float:
        """Support radius 2h [m]."""
        return 2.0 * self.h

    @property
    def eta2(self) -> float:
        """(0.1 h)^2 [m^2]."""
        return (0.1 * self.h) ** 2


@dataclass(frozen=True)
class Periodic:
    """Periodic axes and the offsets added to the other axes when crossing (XPeriodicIncY ...)."""

    x: bool = False
    y: bool = False
    z: bool = False
    inc_x: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inc_y: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inc_z: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def any(self) -> bool:
        """Whether any axis is periodic."""
        return self.x or self.y or self.z

    @property
    def axes(self) -> tuple[bool, bool, bool]:
        """(x, y, z) periodic flags."""
        return (self.x, self.y, self.z)


@dataclass(frozen=True)
class DomainAxis:
    """One ``<simulationdomain>`` coordinate: ``default`` [+- value [%]] or a fixed number."""

    fixed: float | None = None
    value: float = 0.0
    percent: bool = False


@dataclass(frozen=True)
class Domain:
    """``<simulationdomain>`` per axis (posmin, posmax)."""

    posmin: tuple[DomainAxis, DomainAxis, DomainAxis] = (DomainAxis(), DomainAxis(), DomainAxis())
    posmax: tuple[DomainAxis, DomainAxis, DomainAxis] = (DomainAxis(), DomainAxis(), DomainAxis())


@dataclass(frozen=True)
class ParticleCounts:
    """Particle counts per type from Case.xml ``<particles>`` (ids are consecutive fixed, moving, floating, fluid)."""

    nfixed: int
    nmoving: int = 0
    nfloat: int = 0
    nfluid: int = 0

    @property
    def nbound(self) -> int:
        """Fixed + moving + floating."""
        return self.nfixed + self.nmoving + self.nfloat

    @property
    def total(self) -> int:
        """All particles of the case."""
        return self.nbound + self.nfluid


@dataclass(frozen=True)
class SolverConfig:
    """The complete, validated configuration of one run (execution parameters of case-xml.md section 5)."""

    constants: Constants
    particles: ParticleCounts
    step_algorithm: int = 1
    verlet_steps: int = 40
    kernel: int = 2
    visco_treatment: int = 1
    visco: float = 0.0
    visco_bound_factor: float = 1.0
    density_dt: int = 0
    density_dt_value: float = 0.1
    shifting: int = 0
    shift_coef: float = -2.0
    shift_tfs: float = 0.0
    boundary: int = 1
    coef_dt_min: float = 0.05
    dt_ini_param: float = 0.0
    dt_min_param: float = 0.0
    dt_fixed: float = 0.0
    dt_all_particles: bool = False
    rhop_out_min: float = 700.0
    rhop_out_max: float = 1300.0
    min_fluid_stop: float = 0.0
    time_max: float = 1.0
    time_out: float = 0.1
    save_pos_double: bool = False
    periodic: Periodic = field(default_factory=Periodic)
    domain: Domain = field(default_factory=Domain)
    save_extra_parts: str = ""
    cell_div: int = 1
    case_path: str = ""
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        _check_choice("StepAlgorithm", self.step_algorithm, (1, 2))
        _check_choice("Kernel", self.kernel, tuple(SMOOTHING))
        _check_choice("ViscoTreatment", self.visco_treatment, tuple(VISCOSITY))
        _check_choice("DensityDT", self.density_dt, tuple(DDT))
        _check_choice("Shifting", self.shifting, tuple(SHIFTING))
        _check_choice("Boundary", self.boundary, tuple(BOUNDARY))
        _check_choice("CellMode divisor", self.cell_div, (1, 2))
        if self.verlet_steps < 1:
            raise ConfigError(f"parameter VerletSteps={self.verlet_steps}: expected an integer >= 1")
        if self.visco < 0:
            raise ConfigError(f"parameter Visco={self.visco}: expected a value >= 0")
        if self.time_out <= 0:
            raise ConfigError(f"parameter TimeOut={self.time_out}: expected a value > 0")
        if self.time_max < 0:
            raise ConfigError(f"parameter TimeMax={self.time_max}: expected a value >= 0")
        if self.rhop_out_min < self.rhop_out_max and not (
            self.rhop_out_min <= self.constants.rho0 <= self.rhop_out_max
        ):
            raise ConfigError(f"RhopOutMin/Max ({self.rhop_out_min}, {self.rhop_out_max}) must contain "
                              f"rhop0={self.constants.rho0}")
        if self.constants.dim == 2 and self.periodic.y:
            raise ConfigError("periodic Y (YPeriodicInc*) is not allowed in a 2-D case")
        for axis, inc in (("X", self.periodic.inc_x), ("Y", self.periodic.inc_y), ("Z", self.periodic.inc_z)):
            if any(v != 0.0 for v in inc):
                raise ConfigError(f"periodic {axis} with a non-zero offset ({axis}PeriodicInc*) is not supported "
                                  "yet; only offsets of 0 are")
        if self.particles.nmoving:
            raise ConfigError("moving boundaries (<moving> blocks, <motion>) are not supported yet")
        if self.particles.nfloat:
            raise ConfigError("floating bodies (<floating> blocks) are not supported yet")

    # --- derived values -------------------------------------------------------------------------------------
    @property
    def dim(self) -> int:
        """2 or 3."""
        return self.constants.dim

    @property
    def dt_ini(self) -> float:
        """Initial dt: DtIni if > 0, else h/c0 [s]."""
        return self.dt_ini_param if self.dt_ini_param > 0 else self.constants.h / self.constants.cs0

    @property
    def dt_min(self) -> float:
        """Minimum dt: DtMin if > 0, else CoefDtMin h/c0 [s]."""
        return self.dt_min_param if self.dt_min_param > 0 else self.coef_dt_min * self.constants.h / self.constants.cs0

    @property
    def scell(self) -> float:
        """Cell size: 2h (CellMode full, cell_div 1) or h (CellMode half, cell_div 2) [m]."""
        return 2.0 * self.constants.h / self.cell_div

    @property
    def mov_limit(self) -> float:
        """Largest displacement component per step before exclusion: 0.9 Scell [m]."""
        return 0.9 * self.scell

    @property
    def smoothing(self) -> type:
        """Smoothing option class."""
        return SMOOTHING[self.kernel]

    @property
    def viscosity(self) -> type:
        """Viscosity option class."""
        return VISCOSITY[self.visco_treatment]

    @property
    def ddt(self) -> type:
        """DDT option class (NoDdt when DensityDT = 0)."""
        return DDT[self.density_dt]

    @property
    def shifting_option(self) -> type:
        """Shifting option class (NoShifting when Shifting = 0)."""
        return SHIFTING[self.shifting]

    @property
    def boundary_option(self) -> type:
        """Boundary option class."""
        return BOUNDARY[self.boundary]

    def state_options(self) -> frozenset[str]:
        """Options of :mod:`solver.state` whose arrays this run allocates."""
        opts = {"verlet" if self.step_algorithm == 1 else "symplectic"}
        if self.viscosity.has_sps:
            opts.add("sps")
        if self.shifting_option.enabled:
            opts.add("shifting")
        return frozenset(opts)


def _check_choice(key: str, value: int, choices: tuple) -> None:
    if value not in choices:
        raise ConfigError(f"parameter {key}={value} is not valid; expected one of {', '.join(map(str, choices))}")


# --- parameter reading -------------------------------------------------------------------------------------------

_INT_KEYS = {"StepAlgorithm", "VerletSteps", "Kernel", "ViscoTreatment", "DensityDT", "Shifting", "Boundary",
             "SavePosDouble", "DtAllParticles", "PosDouble"}
#: parameter key -> (SolverConfig field, default) for the supported keys
_SUPPORTED: dict[str, tuple[str, Any]] = {
    "StepAlgorithm": ("step_algorithm", 1), "VerletSteps": ("verlet_steps", 40), "Kernel": ("kernel", 2),
    "ViscoTreatment": ("visco_treatment", 1), "Visco": ("visco", None),
    "ViscoBoundFactor": ("visco_bound_factor", 1.0), "DensityDT": ("density_dt", 0),
    "DensityDTvalue": ("density_dt_value", 0.1), "Shifting": ("shifting", 0), "ShiftCoef": ("shift_coef", -2.0),
    "ShiftTFS": ("shift_tfs", 0.0), "Boundary": ("boundary", 1), "CoefDtMin": ("coef_dt_min", 0.05),
    "DtIni": ("dt_ini_param", 0.0), "DtMin": ("dt_min_param", 0.0), "DtFixed": ("dt_fixed", 0.0),
    "DtAllParticles": ("dt_all_particles", 0), "RhopOutMin": ("rhop_out_min", 700.0),
    "RhopOutMax": ("rhop_out_max", 1300.0), "MinFluidStop": ("min_fluid_stop", 0.0), "TimeMax": ("time_max", None),
    "TimeOut": ("time_out", None), "SavePosDouble": ("save_pos_double", 0),
}
#: known keys accepted only at their default (value -> "not supported yet" otherwise); None = any value is inert
_UNSUPPORTED_DEFAULTS: dict[str, Any] = {
    "SlipMode": None, "NoPenetration": None,  # read only with Boundary = 2 (itself not supported yet)
    "ViscoTime": "", "DtFixedFile": "NONE", "IncZ": 0.0, "DomainFixed": "", "DomainFixedXmin": None,
    "DomainFixedYmin": None, "DomainFixedZmin": None, "DomainFixedXmax": None, "DomainFixedYmax": None,
    "DomainFixedZmax": None, "DivCleanKp": 0.0, "ShiftAdvCoef": None, "ShiftAdvALE": None, "ShiftAdvNCPress": None,
}
#: known keys with no effect on this engine (floating bodies absent, debug output, deprecated with a warning)
_INERT = {"RigidAlgorithm", "FtPause", "FtIgnoreRadius", "FtSaveAce", "TimeOutExtra", "WrnPartsOut", "PartsOutMax",
          "SaveExtraParts", "InOutMode", "InOutReleaseShift"}  # the InOut keys are read by solver.inout
_PERIODIC_KEYS = ("XPeriodicIncY", "XPeriodicIncZ", "YPeriodicIncX", "YPeriodicIncZ", "ZPeriodicIncX",
                  "ZPeriodicIncY", "XYPeriodic", "XZPeriodic", "YZPeriodic")
_OVERRIDE_ONLY = {"cflnumber", "CellMode"}
#: CellMode -> cells per 2h (sph-core.md 8.1: ScellDiv)
_CELL_DIV = {"full": 1, "2h": 1, "half": 2, "h": 2}
#: <execution><special> sections that change the physics and are not implemented by this engine
_SPECIAL_UNSUPPORTED = ("damping", "accinputs", "wavepaddles", "mlayerpistons", "relaxationzones", "chrono",
                        "moorings", "forcepoints", "flexstrucs", "shifting", "timeout", "boundextrap", "boundcorr",
                        "initialize", "vres")
#: sections that only add outputs: ignored with a warning
_SPECIAL_IGNORED = ("gauges", "savedt", "outputparts")


def _check_special(case: Any, warnings: list[str]) -> None:
    """Reject <special> sections that would change the results; warn about output-only ones (inout is the zones')."""
    special = getattr(case, "special", None)
    if special is None:
        return
    for child in special:
        tag = child.tag if isinstance(child.tag, str) else ""
        if not tag or tag.startswith("_"):
            continue
        loc = where(getattr(case, "path", None), getattr(child, "sourceline", None), tag)
        if tag in _SPECIAL_UNSUPPORTED:
            raise ConfigError(f"{loc}<special><{tag}> is not supported yet by the solver")
        if tag in _SPECIAL_IGNORED:
            warnings.append(f"<special><{tag}> is not supported yet and is ignored (outputs only)")


class _Param:
    """One parameter text with its origin for error messages."""

    def __init__(self, key: str, text: str, origin: str) -> None:
        self.key = key
        self.text = str(text).strip()
        self.origin = origin

    def fail(self, expected: str) -> ConfigError:
        return ConfigError(f"{self.origin}parameter {self.key}={self.text!r}: expected {expected}")

    def as_int(self) -> int:
        if self.text.startswith("#"):
            raise self.fail("a literal value (expressions starting with '#' are not supported yet)")
        try:
            return int(self.text)
        except ValueError:
            raise self.fail("an integer") from None

    def as_float(self) -> float:
        if self.text.startswith("#"):
            raise self.fail("a literal value (expressions starting with '#' are not supported yet)")
        try:
            v = float(self.text)
        except ValueError:
            raise self.fail("a real number") from None
        if not math.isfinite(v):
            raise self.fail("a finite real number")
        return v


def _iter_parameters(params: Any) -> list[tuple[str, str, int | None]]:
    """(key, text, line) of a CaseXml ``parameters`` object (mapping-like or element list), tolerant of its API."""
    if params is None:
        return []
    out: list[tuple[str, str, int | None]] = []
    items = None
    for attr in ("items", "values", "params", "entries"):
        obj = getattr(params, attr, None)
        if obj is None:
            continue
        items = obj() if callable(obj) and attr == "items" else obj
        break
    if items is None and isinstance(params, Mapping):
        items = params.items()
    if isinstance(items, Mapping):
        items = items.items()
    lines = getattr(params, "lines", None) or getattr(params, "sourcelines", None) or {}
    for item in items or ():
        if isinstance(item, tuple) and len(item) == 2:
            key, val = item
            text = getattr(val, "text", getattr(val, "value", val))
            line = getattr(val, "line", getattr(val, "sourceline", None))
            if line is None and isinstance(lines, Mapping):
                line = lines.get(key)
            out.append((str(key), "" if text is None else str(text), line))
    return out


def _constants_from(case: Any) -> Constants:
    c = getattr(case, "constants", None)
    if c is None:
        raise CaseError(f"{where(getattr(case, 'path', None))}Case.xml has no <constants>")

    def get(*names: str, default: Any = None) -> Any:
        for n in names:
            if isinstance(c, Mapping) and n in c:
                return c[n]
            if hasattr(c, n):
                return getattr(c, n)
        if default is None:
            raise CaseError(f"{where(getattr(case, 'path', None), None, 'constants')}missing <{names[0]}>")
        return default

    data2d = get("data2d", "simulate2d", "is2d")
    g = get("gravity")
    g = tuple(float(v) for v in (g if not hasattr(g, "x") else (g.x, g.y, g.z)))
    eps = get("eps", default=0.0) or 0.0
    warnings = []
    if float(eps) != 0.0:
        warnings.append("constant eps (XSPH) is ignored")
    return Constants(dim=2 if bool(data2d) else 3, posy2d=float(get("data2dposy", "posy2d", default=0.0) or 0.0),
                     gravity=g, cflnumber=float(get("cflnumber", "cfl")), gamma=float(get("gamma")),
                     rho0=float(get("rhop0", "rho0")), dp=float(get("dp")), h=float(get("h")), b=float(get("b")),
                     massbound=float(get("massbound")), massfluid=float(get("massfluid")))


def _counts_from(case: Any) -> ParticleCounts:
    p = getattr(case, "particles", None)
    if p is None:
        raise CaseError(f"{where(getattr(case, 'path', None))}Case.xml has no <particles>")
    counts_attr = getattr(p, "counts", None)
    if isinstance(counts_attr, tuple) and len(counts_attr) == 4:
        return ParticleCounts(*(int(v) for v in counts_attr))
    direct = [getattr(p, n, None) for n in ("nfixed", "nmoving", "nfloat", "nfluid")]
    if all(v is not None for v in direct):
        return ParticleCounts(*(int(v) for v in direct))
    counts = {"fixed": 0, "moving": 0, "floating": 0, "fluid": 0}
    for blk in getattr(p, "blocks", None) or ():
        kind = str(getattr(blk, "kind", getattr(blk, "type", getattr(blk, "tag", "")))).lower()
        kind = {"0": "fixed", "1": "moving", "2": "floating", "3": "fluid", "float": "floating"}.get(kind, kind)
        if kind.endswith("fixed"):
            kind = "fixed"
        if kind not in counts:
            raise CaseError(f"{where(getattr(case, 'path', None), None, 'particles')}unknown block type {kind!r}")
        counts[kind] += int(blk.count)
    return ParticleCounts(counts["fixed"], counts["moving"], counts["floating"], counts["fluid"])


_AXIS_RE = re.compile(r"^default(?:([+-])([0-9.eE+-]+)(%?))?$")


def _parse_axis(text: Any, is_min: bool, origin: str) -> DomainAxis:
    mode = getattr(text, "mode", None)
    if mode is not None:  # formats.casexml.DomainValue (percent as a fraction)
        value = float(getattr(text, "value", 0.0))
        return {"default": DomainAxis(), "fixed": DomainAxis(fixed=value), "delta": DomainAxis(value=value),
                "percent": DomainAxis(value=100.0 * value, percent=True)}[mode]
    t = re.sub(r"\s+", "", str(text)).lower()
    m = _AXIS_RE.match(t)
    if m:
        if m.group(1) is None:
            return DomainAxis()
        if (m.group(1) == "+") == is_min:
            raise CaseError(f"{origin}<simulationdomain> value {text!r}: posmin only allows 'default - v', "
                            "posmax only 'default + v'")
        return DomainAxis(value=float(m.group(2)), percent=m.group(3) == "%")
    try:
        return DomainAxis(fixed=float(t))
    except ValueError:
        raise CaseError(f"{origin}<simulationdomain> value {text!r}: expected 'default', 'default +- v[%]' or a "
                        "number") from None


def _domain_from(case: Any) -> Domain:
    """<simulationdomain> from CaseXml (``simulation_domain``/``simulationdomain``) or, failing that, from the file."""
    sd = None
    for holder in (case, getattr(case, "parameters", None)):
        for name in ("simulation_domain", "simulationdomain", "domain"):
            sd = getattr(holder, name, None) if holder is not None else None
            if sd is not None:
                break
        if sd is not None:
            break
    texts: dict[str, tuple[str, str, str]] = {}
    if sd is not None:
        for side in ("posmin", "posmax"):
            v = getattr(sd, side, None)
            if isinstance(v, Mapping):
                texts[side] = (v.get("x", "default"), v.get("y", "default"), v.get("z", "default"))
            elif v is not None and hasattr(v, "x"):
                texts[side] = (v.x, v.y, v.z)
            elif v is not None:
                texts[side] = tuple(v)
    elif getattr(case, "path", None) and Path(case.path).is_file():
        from lxml import etree

        root = etree.parse(str(case.path), etree.XMLParser(resolve_entities=False, no_network=True)).getroot()
        node = root.find("execution/parameters/simulationdomain")
        if node is not None:
            for side in ("posmin", "posmax"):
                e = node.find(side)
                if e is not None:
                    texts[side] = tuple(e.get(a, "default") for a in "xyz")
    origin = where(getattr(case, "path", None))
    dmin = tuple(_parse_axis(t, True, origin) for t in texts.get("posmin", ("default",) * 3))
    dmax = tuple(_parse_axis(t, False, origin) for t in texts.get("posmax", ("default",) * 3))
    return Domain(posmin=dmin, posmax=dmax)  # type: ignore[arg-type]


def load_config(case: Any, overrides: Mapping[str, str] | None = None) -> SolverConfig:
    """Build the validated :class:`SolverConfig` of a case.

    Args:
        case: a ``formats.casexml.CaseXml`` (``constants``, ``particles``, ``parameters``, ``path``).
        overrides: XML parameter key -> text from the command line (``-viscoart:0.1`` becomes
            ``{"ViscoTreatment": "1", "Visco": "0.1"}``); also ``cflnumber`` and ``CellMode``.

    Raises:
        CaseError: bad or missing constants/particles.
        ConfigError: a bad parameter value or combination, or an option that is not supported yet.
    """
    path = getattr(case, "path", None)
    consts = _constants_from(case)
    counts = _counts_from(case)
    params: dict[str, _Param] = {}
    for key, text, line in _iter_parameters(getattr(case, "parameters", None)):
        params[key] = _Param(key, text, where(path, line, "parameter"))
    for key, text in (overrides or {}).items():
        params[key] = _Param(key, text, "command line: ")
    warnings: list[str] = []
    values: dict[str, Any] = {}
    _check_special(case, warnings)

    # legacy keys
    if "DeltaSPH" in params:
        if "DensityDT" in params and "DensityDT" not in (overrides or {}):
            raise ConfigError(f"{params['DeltaSPH'].origin}parameters DeltaSPH and DensityDT cannot be used together")
        v = params.pop("DeltaSPH").as_float()
        if v > 0 and "DensityDT" not in params:
            params["DensityDT"] = _Param("DensityDT", "1", "DeltaSPH: ")
            params["DensityDTvalue"] = _Param("DensityDTvalue", repr(v), "DeltaSPH: ")
        warnings.append("parameter DeltaSPH is deprecated; use DensityDT and DensityDTvalue")
    if "PosDouble" in params:
        v = params.pop("PosDouble").as_int()
        params.setdefault("SavePosDouble", _Param("SavePosDouble", "1" if v == 2 else "0", "PosDouble: "))
        warnings.append("parameter PosDouble is deprecated; use SavePosDouble")

    periodic = {"x": False, "y": False, "z": False}
    inc = {"x": [0.0, 0.0, 0.0], "y": [0.0, 0.0, 0.0], "z": [0.0, 0.0, 0.0]}
    cell_mode = "full"
    cfl = None
    for key, p in params.items():
        if key in _SUPPORTED:
            fname, _default = _SUPPORTED[key]
            values[fname] = p.as_int() if key in _INT_KEYS else p.as_float()
        elif key in _PERIODIC_KEYS:
            if key.endswith("Periodic"):
                continue
            axis, other = key[0].lower(), key[-1].lower()
            periodic[axis] = True
            inc[axis]["xyz".index(other)] = p.as_float()
        elif key in _UNSUPPORTED_DEFAULTS:
            default = _UNSUPPORTED_DEFAULTS[key]
            if default is None:
                continue
            if isinstance(default, float):
                bad = p.as_float() != default
            else:
                bad = p.text.upper() != str(default).upper()
            if bad:
                raise ConfigError(f"{p.origin}parameter {key}={p.text!r} is not supported yet "
                                  f"(only the default {default!r} is accepted)")
        elif key in _INERT:
            if key == "PartsOutMax":
                warnings.append("parameter PartsOutMax is deprecated and ignored (use MinFluidStop)")
            if key == "SaveExtraParts":
                values["save_extra_parts"] = p.text
        elif key == "cflnumber":
            cfl = p.as_float()
        elif key == "CellMode":
            cell_mode = p.text.lower()
            if cell_mode not in _CELL_DIV:
                raise ConfigError(f"{p.origin}CellMode {p.text!r}: expected one of full, 2h, half, h")
            values["cell_div"] = _CELL_DIV[cell_mode]
        else:
            warnings.append(f"unknown parameter {key!r} ignored")
    for key in ("XYPeriodic", "XZPeriodic", "YZPeriodic"):
        if key in params:
            a, b = key[0].lower(), key[1].lower()
            for ax in "xyz":
                periodic[ax] = ax in (a, b)
                inc[ax] = [0.0, 0.0, 0.0]
    for key in ("Visco", "TimeMax", "TimeOut"):
        if key not in params:
            raise ConfigError(f"{where(path, None, 'parameters')}required parameter {key} is missing")
    if values.get("boundary", 1) == 2:
        raise ConfigError(f"{params['Boundary'].origin}Boundary=2 (mDBC) is not supported yet; use Boundary=1 (DBC)")
    if values.get("shifting", 0) == 4:
        raise ConfigError(f"{params['Shifting'].origin}Shifting=4 (advanced shifting) is not supported yet")
    if values.get("density_dt", 0) == 0:
        values["density_dt_value"] = 0.0
    if values.get("density_dt", 0) in (2, 3) and consts.gravity[2] == 0.0:
        warnings.append("DensityDT 2/3 with g_z = 0 reduces to DensityDT 1")
    if values.get("dt_ini_param", 0.0) < 0:
        values["dt_ini_param"] = 0.0
    if cfl is not None:
        consts = Constants(**{**consts.__dict__, "cflnumber": cfl})
    for k in ("dt_all_particles", "save_pos_double"):
        if k in values:
            values[k] = bool(values[k])
    for w in warnings:
        log.warning(w)
    return SolverConfig(constants=consts, particles=counts,
                        periodic=Periodic(periodic["x"], periodic["y"], periodic["z"], tuple(inc["x"]),
                                          tuple(inc["y"]), tuple(inc["z"])),
                        domain=_domain_from(case), case_path=str(path or ""), warnings=tuple(warnings), **values)


def load_case(path_without_ext: str | Path) -> tuple[Any, Any, Any]:
    """Read ``<case>.xml`` and ``<case>.bi4``: returns (CaseXml, CaseInfo, PartData) for :func:`load_config`.

    Raises:
        ReadError / CaseError: from ``formats`` when a file is missing or malformed.
    """
    if _casexml is None or _partdata is None:
        raise ConfigError("formats.casexml / formats.partdata are not available in this installation")
    base = Path(path_without_ext)
    if base.suffix.lower() in (".xml", ".bi4"):
        base = base.with_suffix("")
    case = _casexml.read_case_xml(base.with_suffix(".xml"))
    info, part = _partdata.read_case_bi4(base.with_suffix(".bi4"))
    return case, info, part
