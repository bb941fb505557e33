"""Materials and the calibration of the LDEM bar law (paper Section 2, eqs. 1-2 and 7-16).

A cubic module of size L has normal bars (edges and centre-to-centre links, length
L_n = L) and diagonal bars (centre to corner, L_d = sqrt(3)/2 L). Their areas make the
lattice elastically equivalent to an isotropic solid (eqs. 1-2)::

    A_n = L^2 / (2 (1 + nu)),    A_d = (2 / sqrt(3)) delta A_n,    delta = 9 nu / (4 - 8 nu)

The bilinear tension law of a bar is fixed by its critical strain eps_p (eq. 12) and its
ultimate strain eps_u (eq. 13)::

    eps_p = sqrt(G_f / (d_eq E)),    eps_u = eps_p d_eq (A*_i / A_i) (2 / L_i)

with the equivalent length d_eq = s^2 R_e (eq. 16), s = K_c / (sigma_p sqrt(R_e)) (eq. 15)
and K_c = sqrt(G_f E). See docs/calibration.md for the two conventions of the equivalent
fracture area A*_i and how each compares with the paper's numbers.

A crushable material (a crushing stress sigma_c; not in the paper, whose law is linear in
compression) gives its bars a compressive plateau at the yield strains of
:func:`crushing_strains`, chosen so that every bar that a uniaxial stress along a lattice axis
shortens reaches its plateau at that stress sigma_c (docs/calibration.md, "Crushing")::

    eps_c,n = sigma_c / E,    eps_c,d = (1 - 2 nu) sigma_c / (3 E)

The diagonals' eps_c,d bounds the mean strain of a module's eight diagonals (their share of the
volume change, which holds any state where all diagonals shorten alike); each diagonal on its own
crushes at eps_c,s = eps_c,d (1 + nu) / nu, where a lattice in simple shear reaches tau = sigma_c,
the shear onset of a principal-stress criterion (docs/calibration.md, "The module criterion").
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, field
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from ldem.errors import CalibrationError, InputError
from ldem.kernels import bars as _kernel

#: Coefficient of the equivalent fracture area A* = c_A L^2 (paper, after eq. 7).
C_A_DEFAULT = 3.0 / 22.0
#: Conventions for A*_i: "legacy" (A*/A_i the same for every bar, A* = c_A L^2 over A_n)
#: or "text" (A*_i = c_A L_i^2 for each bar, as the paper's text reads).
FRACTURE_AREA_CONVENTIONS = ("legacy", "text")
NORMAL, DIAGONAL = 0, 1
#: Poisson's ratios for which the cubic lattice is equivalent to the isotropic solid (paper, after eq. 2).
NU_RANGE = (0.20, 0.30)


class BarLaw(IntEnum):
    """Unloading of the bilinear bar law (ldem.kernels.bars): "residual", the paper's law
    (unloading with the initial stiffness, a residual strain), or "damage" (secant unloading)."""

    RESIDUAL = _kernel.RESIDUAL
    DAMAGE = _kernel.DAMAGE

    @staticmethod
    def of(name: str) -> "BarLaw":
        return BarLaw[name.upper()]


@dataclass(frozen=True)
class Material:
    """An isotropic material, elastic or fracturing (SI units).

    Parameters
    ----------
    name : str
    E : float
        Young's modulus [Pa].
    nu : float
        Poisson's ratio [-].
    rho : float
        Mass density [kg/m^3].
    Gf : float, optional
        Mean fracture energy G_f [J/m^2]; None for a material that never breaks.
    sigma_p : float, optional
        Tensile strength [Pa] (eq. 15).
    Re : float, optional
        Characteristic size of the structure R_e [m] (eq. 15); it sets the brittleness
        number s but cancels out of d_eq = K_c^2 / sigma_p^2.
    d_eq : float, optional
        Equivalent length [m], given directly instead of sigma_p (eq. 11).
    Kc : float, optional
        Fracture toughness [Pa m^0.5]; default sqrt(G_f E).
    sigma_c : float, optional
        Crushing stress [Pa]: the plateau of uniaxial compression (lattice bars,
        :func:`crushing_strains`); None: linear in compression (the paper's law).
    densification_strain : float, optional
        Compressive bar strain [-] beyond which a crushed bar stiffens again with EA
        (densification); None: the plateau has no end. Needs sigma_c.
    """

    name: str
    E: float
    nu: float
    rho: float
    Gf: float | None = None
    sigma_p: float | None = None
    Re: float | None = None
    d_eq: float | None = None
    Kc: float | None = None
    sigma_c: float | None = None
    densification_strain: float | None = None

    def __post_init__(self):
        problems = material_problems(self)
        if problems:
            raise InputError(problems)

    @property
    def fractures(self) -> bool:
        """True when the material has a fracture energy (can be a lattice material)."""
        return self.Gf is not None

    @property
    def wave_speed(self) -> float:
        """Bar wave speed C_p = sqrt(E / rho) [m/s] (eq. 5)."""
        return math.sqrt(self.E / self.rho)


def material_problems(m: Material) -> list[str]:
    """All the problems of a material description, one line each (empty when valid)."""
    key = f"materials.{m.name}"
    out = []

    def positive(attr, unit, meaning, optional=False):
        value = getattr(m, attr)
        if value is None and optional:
            return
        if value is None or not np.isfinite(value) or value <= 0:
            out.append(f"{key}.{attr} = {value} {unit}: must be > 0 ({meaning})")

    positive("E", "Pa", "Young's modulus")
    positive("rho", "kg/m^3", "mass density")
    if m.nu is None or not np.isfinite(m.nu) or not (-1.0 < m.nu < 0.5):
        out.append(f"{key}.nu = {m.nu}: must be in (-1, 0.5) (Poisson's ratio of a stable solid)")
    positive("Gf", "J/m^2", "fracture energy per unit crack area", optional=True)
    positive("sigma_p", "Pa", "tensile strength", optional=True)
    positive("Re", "m", "characteristic size of the structure", optional=True)
    positive("d_eq", "m", "equivalent length", optional=True)
    positive("Kc", "Pa m^0.5", "fracture toughness", optional=True)
    positive("sigma_c", "Pa", "crushing stress", optional=True)
    out += crushing_problems(m, key)
    if m.Gf is not None and m.sigma_p is None and m.d_eq is None:
        out.append(f"{key}.sigma_p = None Pa: required when Gf is given and d_eq is not "
                   f"(tensile strength; or give {key}.d_eq [m] directly)")
    return out


def crushing_problems(m: Material, key: str) -> list[str]:
    """The problems of the crushing keys (sigma_c, densification_strain) of a material."""
    d = m.densification_strain
    if d is None:
        return []
    if m.sigma_c is None:
        return [f"{key}.densification_strain = {d}: needs {key}.sigma_c [Pa] (densification ends the "
                "crushing plateau)"]
    if not (np.isfinite(d) and 0.0 < d < 1.0):
        return [f"{key}.densification_strain = {d}: must be in (0, 1) (compressive bar strain where "
                "densification begins)"]
    if m.sigma_c is not None and np.isfinite(m.sigma_c) and m.sigma_c > 0 and d <= m.sigma_c / m.E:
        return [f"{key}.densification_strain = {d}: must be > sigma_c / E = {m.sigma_c / m.E:.4g} (the "
                "yield strain of the normal bars), or the plateau would be empty"]
    return []


class CrushingStrains(NamedTuple):
    """Compressive yield strains [-] of the bars of a crushable material in uniaxial stress
    sigma_c along a lattice axis: ``normal`` (each normal bar's own cap) and ``diagonal`` (the
    strain of a module's diagonals there; they crush by the module criterion, on the module's
    principal stresses)."""

    normal: float
    diagonal: float


def crushing_strains(m: Material) -> CrushingStrains:
    """Compressive yield strains of the bars of a material with crushing stress sigma_c: the
    strains of the two bar kinds in uniaxial stress sigma_c along a lattice axis, sigma_c / E
    and (1 - 2 nu) sigma_c / (3 E), so that all bars that the load shortens reach their plateau
    together and the plateau stress is sigma_c (docs/calibration.md, "Crushing")."""
    return CrushingStrains(m.sigma_c / m.E, (1.0 - 2.0 * m.nu) * m.sigma_c / (3.0 * m.E))


@dataclass(frozen=True)
class Calibration:
    """The bar law of one material on a lattice of module size L (SI units).

    ``area_ratio_*`` is A*_i / A_i, the equivalent fracture area over the bar area.
    """

    material: str
    spacing: float
    fracture_area: str
    c_A: float
    Kc: float
    s: float
    d_eq: float
    eps_p: float
    eps_u_normal: float
    eps_u_diagonal: float
    A_normal: float
    A_diagonal: float
    L_normal: float
    L_diagonal: float
    A_star_normal: float
    A_star_diagonal: float
    delta: float
    max_spacing: float = field(default=float("nan"))

    @property
    def area_ratio_normal(self) -> float:
        return self.A_star_normal / self.A_normal

    @property
    def area_ratio_diagonal(self) -> float:
        return self.A_star_diagonal / self.A_diagonal

    def as_dict(self) -> dict:
        d = asdict(self)
        d["area_ratio_normal"] = self.area_ratio_normal
        d["area_ratio_diagonal"] = self.area_ratio_diagonal
        return d


def delta(nu):
    """delta = 9 nu / (4 - 8 nu) of eq. 2 [-]."""
    return 9.0 * nu / (4.0 - 8.0 * nu)


def normal_area(nu, L):
    """Area of a normal bar A_n = L^2 / (2 (1 + nu)) [m^2] (eq. 1)."""
    return L * L / (2.0 * (1.0 + nu))


def diagonal_area(nu, L):
    """Area of a diagonal bar A_d = (2 / sqrt(3)) delta A_n [m^2] (eq. 2)."""
    return 2.0 / math.sqrt(3.0) * delta(nu) * normal_area(nu, L)


def fracture_areas(nu, L, convention="legacy", c_A=C_A_DEFAULT):
    """Equivalent fracture areas (A*_n, A*_d) [m^2] of the two bar kinds.

    "legacy": A*_n = c_A L^2 and A*_d / A_d = A*_n / A_n (the ratio is the same for every
    bar); "text": A*_i = c_A L_i^2 with L_d = sqrt(3)/2 L.
    """
    if convention not in FRACTURE_AREA_CONVENTIONS:
        raise InputError([f"fracture_area = {convention!r}: must be one of {FRACTURE_AREA_CONVENTIONS}"])
    A_n, A_d = normal_area(nu, L), diagonal_area(nu, L)
    a_star_n = c_A * L * L
    if convention == "legacy":
        return a_star_n, a_star_n / A_n * A_d
    return a_star_n, c_A * 0.75 * L * L


def fracture_area_rule(fracture_area) -> tuple[str, float]:
    """(convention, c_A) of a ``fracture_area`` setting: a convention name with the paper's
    c_A = 3/22, or a number, the coefficient c_A of A* = c_A L^2 with the "legacy" convention."""
    if isinstance(fracture_area, str):
        return fracture_area, C_A_DEFAULT
    c_A = float(fracture_area)
    if not (math.isfinite(c_A) and c_A > 0):
        raise InputError([f"fracture_area = {fracture_area!r}: must be one of {FRACTURE_AREA_CONVENTIONS} "
                          "or a coefficient c_A > 0 of A* = c_A L^2 (the paper's is 3/22 = 0.1364)"])
    return "legacy", c_A


def toughness(m: Material) -> float:
    """K_c [Pa m^0.5]: given, or sqrt(G_f E) (the LEFM relation behind eq. 9)."""
    return m.Kc if m.Kc is not None else math.sqrt(m.Gf * m.E)


def equivalent_length(m: Material) -> tuple[float, float]:
    """(d_eq [m], s [-]) from eqs. 15-16, or d_eq as given (then s is NaN)."""
    if m.d_eq is not None:
        s = math.sqrt(m.d_eq / m.Re) if m.Re is not None else float("nan")
        return m.d_eq, s
    Kc = toughness(m)
    if m.Re is None:
        return (Kc / m.sigma_p) ** 2, float("nan")
    s = Kc / (m.sigma_p * math.sqrt(m.Re))
    return s * s * m.Re, s


def bar_strains(Gf, d_eq, E, area_ratio, L):
    """Critical and ultimate strains of bars (eqs. 12-13); works on arrays.

    Gf [J/m^2], d_eq [m], E [Pa], area_ratio = A*_i/A_i [-], L = bar length [m].
    Returns (eps_p, eps_u) [-].
    """
    eps_p = np.sqrt(np.asarray(Gf, dtype=float) / (d_eq * E))
    eps_u = eps_p * d_eq * area_ratio * 2.0 / L
    return eps_p, eps_u


def calibrate(material: Material, spacing: float, fracture_area: str | float = "legacy",
              warn: bool = True) -> Calibration:
    """Calibrate the bar law of ``material`` on modules of size ``spacing`` [m].

    fracture_area : the convention of A*_i ("legacy" or "text", with the paper's c_A = 3/22)
    or a number, the coefficient c_A of A* = c_A L^2 with the "legacy" convention.

    Raises CalibrationError when eps_u < eps_p for either bar kind (eq. 14), naming the
    largest module size that would work. Warns when nu is outside [0.20, 0.30], where the
    cubic lattice is no longer equivalent to the continuum in shear.
    """
    m = material
    if not m.fractures:
        raise CalibrationError(f"material '{m.name}' has no fracture energy Gf: it cannot be a lattice material")
    if not spacing > 0:
        raise InputError([f"spacing = {spacing} m: must be > 0 (module size L)"])
    if warn and not (NU_RANGE[0] <= m.nu <= NU_RANGE[1]):
        warnings.warn(f"material '{m.name}': nu = {m.nu} is outside [0.20, 0.30]; the cubic lattice "
                      "is no longer equivalent to the isotropic solid in shear (paper, after eq. 2)",
                      stacklevel=2)
    L, L_d = spacing, math.sqrt(3.0) / 2.0 * spacing
    A_n, A_d = normal_area(m.nu, L), diagonal_area(m.nu, L)
    convention, c_A = fracture_area_rule(fracture_area)
    a_star_n, a_star_d = fracture_areas(m.nu, L, convention, c_A)
    d_eq, s = equivalent_length(m)
    eps_p, eps_u_n = bar_strains(m.Gf, d_eq, m.E, a_star_n / A_n, L)
    _, eps_u_d = bar_strains(m.Gf, d_eq, m.E, a_star_d / A_d, L_d)
    # eps_u / eps_p scales as 1/L at fixed area ratios (which do not depend on L).
    max_spacing = min(L * float(eps_u_n / eps_p), L * float(eps_u_d / eps_p))
    # Relative tolerance: at L = max_spacing round-off can put eps_u an ulp below eps_p.
    if min(eps_u_n, eps_u_d) < eps_p * (1.0 - 1e-9):
        raise CalibrationError(
            f"material '{m.name}': eps_u < eps_p on modules of L = {L:.4g} m (eq. 14): "
            f"d_eq = {d_eq:.4g} m is too short; the largest module size that works is "
            f"L = {max_spacing:.4g} m")
    return Calibration(
        material=m.name, spacing=L, fracture_area=convention, c_A=c_A, Kc=toughness(m), s=s,
        d_eq=d_eq, eps_p=float(eps_p), eps_u_normal=float(eps_u_n), eps_u_diagonal=float(eps_u_d),
        A_normal=A_n, A_diagonal=A_d, L_normal=L, L_diagonal=L_d, A_star_normal=a_star_n,
        A_star_diagonal=a_star_d, delta=delta(m.nu), max_spacing=max_spacing)


#: The paper's Table 1 (Section 4.2). R_e = d_eq / s^2 from the paper's Section 5.1.2
#: (core 10 mm, glue 3.78 mm); it only sets s, since d_eq = K_c^2 / sigma_p^2.
#: The core is linear in compression, as in the paper; ``sigma_c`` in its config table makes
#: it crushable (XPS_SIGMA_C below is the data-sheet value for it).
PRESETS = {
    "core": dict(E=28e6, nu=0.30, rho=40.0, Gf=133.0, sigma_p=0.7e6, Re=0.010),
    "glue": dict(E=162e6, nu=0.25, rho=1500.0, Gf=3324.0, sigma_p=13e6, Re=0.00378),
    "skin": dict(E=7000e6, nu=0.33, rho=1300.0),
}


#: Crushing stress of XPS for the "core" preset [Pa], to set as ``sigma_c`` (not a default).
#: XPS boards are classed by their compressive stress at 10 % strain, CS(10\Y), EN 826 (EN 13164);
#: for XPS the yield comes before 10 %, so CS(10) is the plateau. RAVATHERM XPS X 300, X 500,
#: X 700 (Ravago Building Solutions data sheets): CS(10\Y) = 300, 500, 700 kPa with elastic
#: moduli 15-20, 20-25 and 20-25 MPa. 0.5 MPa is the grade whose modulus is nearest to the
#: core's E = 28 MPa (Table 1); the documented range is 0.3-0.7 MPa (docs/calibration.md).
XPS_SIGMA_C = 0.5e6
XPS_SIGMA_C_RANGE = (0.3e6, 0.7e6)


def preset(name: str) -> Material:
    """A material of the paper's Table 1: 'core' (XPS), 'glue' (polyurethane), 'skin' (GRP)."""
    if name not in PRESETS:
        raise InputError([f"material preset = {name!r}: must be one of {sorted(PRESETS)}"])
    return Material(name=name, **PRESETS[name])
