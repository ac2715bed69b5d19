"""The rig as a ROSS finite-element rotor, reduced to its lateral modes below 1 kHz.

Timoshenko steel shaft elements with real density (ROSS ``ShaftElement``), the disc at midspan
(``DiskElement``), the two bearings as ``BearingElement`` springs and dampers, and a short
overhang to the coupling hub (docs/simulator-ross.md "FE model"). The lateral DOFs
(x, y, alpha, beta per node) are projected on the undamped modes of (K, M) below
``MODE_CUTOFF_HZ``: with mass-normalised modes Phi, M_r = I, K_r = Phi^T K Phi,
C_r(W) = Phi^T (C + W G) Phi (modal truncation). ROSS is imported lazily.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.linalg import eigh

from ..errors import MissingExtra
from .rigs import RotorParams, damping_ratio

__all__ = ["N_SPAN", "OVERHANG_M", "MODE_CUTOFF_HZ", "STEEL_RHO", "STEEL_G_PA", "AL_RHO",
           "DISC_OD_M", "POINTS", "COUPLING", "BEARING_A", "DISC", "BEARING_B", "ModalModel",
           "import_ross", "disc_inertia", "build_rotor", "lateral_dofs", "bearing_damping",
           "modal_model"]

N_SPAN = 8                  # shaft elements between the bearings (disc at the middle node)
OVERHANG_M = 0.04           # bearing A to the coupling hub
MODE_CUTOFF_HZ = 1000.0     # modes kept: below 1 kHz (static error at the disc <= 0.2 %)
STEEL_RHO = 7850.0          # kg/m^3
STEEL_G_PA = 81.2e9         # shear modulus
AL_RHO = 2700.0             # aluminium disc
DISC_OD_M = {"rotor-kit": 0.075}    # rigs with a solid disc; others: thin impeller from Ip

COUPLING, BEARING_A, DISC, BEARING_B = 0, 1, 1 + N_SPAN // 2, 1 + N_SPAN
POINTS = (COUPLING, BEARING_A, DISC, BEARING_B)
"""Nodes where forces act or the probes look; rows 2j (x) and 2j+1 (y) of ModalModel.b."""


def import_ross():
    """Import ROSS with its REFPROP banner silenced (it writes to the C-level stdout)."""
    try:
        with _silenced_fds():
            import ross
    except ImportError as exc:
        raise MissingExtra("ross", "the ROSS physics (--physics ross)") from exc
    return ross


@contextlib.contextmanager
def _silenced_fds():
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        with open(os.devnull, "w") as sink, contextlib.redirect_stdout(sink), \
                contextlib.redirect_stderr(sink):
            yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


def disc_inertia(name: str, ro: RotorParams) -> tuple[float, float]:
    """(Ip, Id) of the disc: solid aluminium disc of the rig's mass, or a thin impeller.

    Solid disc, bore = shaft: thickness w = m / (rho pi (R^2 - r^2)), Ip = m (R^2 + r^2) / 2,
    Id = m (3 (R^2 + r^2) + w^2) / 12; thin impeller: Ip from the rig, Id = Ip / 2.
    """
    od = DISC_OD_M.get(name)
    if od is None:
        return ro.ip_kgm2, 0.5 * ro.ip_kgm2
    big, small = 0.5 * od, 0.5 * ro.shaft_d_m
    width = ro.mass_kg / (AL_RHO * math.pi * (big**2 - small**2))
    rr = big**2 + small**2
    return 0.5 * ro.mass_kg * rr, ro.mass_kg * (3.0 * rr + width**2) / 12.0


def build_rotor(name: str, ro: RotorParams, kb_a: tuple[float, float],
                kb_b: tuple[float, float], cb_a: tuple[float, float],
                cb_b: tuple[float, float]):
    """The ROSS rotor: overhang + N_SPAN elements, disc at DISC, bearings at A and B."""
    rs = import_ross()
    steel = rs.Material(name="rig_steel", rho=STEEL_RHO, E=ro.e_modulus_pa, G_s=STEEL_G_PA)
    lengths = [OVERHANG_M] + [ro.span_m / N_SPAN] * N_SPAN
    shaft = [rs.ShaftElement(L=length, idl=0.0, odl=ro.shaft_d_m, material=steel,
                             shear_effects=True, rotary_inertia=True, gyroscopic=True)
             for length in lengths]
    ip, id_ = disc_inertia(name, ro)
    disc = [rs.DiskElement(n=DISC, m=ro.mass_kg, Id=id_, Ip=ip)]
    bearings = [rs.BearingElement(n=n, kxx=k[0], kyy=k[1], cxx=c[0], cyy=c[1])
                for n, k, c in ((BEARING_A, kb_a, cb_a), (BEARING_B, kb_b, cb_b))]
    with _silenced_fds():
        return rs.Rotor(shaft, disc, bearings)


def lateral_dofs(ndof: int) -> np.ndarray:
    """ROSS orders x, y, z, alpha, beta, theta per node; lateral bending is x, y, alpha, beta."""
    return np.array([i for i in range(ndof) if i % 6 in (0, 1, 3, 4)])


def _modes(rotor) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lateral DOFs and the undamped non-rotating modes (w^2, mass-normalised Phi)."""
    lat = lateral_dofs(rotor.ndof)
    sub = np.ix_(lat, lat)
    w2, phi = eigh(rotor.K(0.0)[sub], rotor.M()[sub])
    return lat, w2, phi


def _first_xi(w2: np.ndarray, phi: np.ndarray, rows: list, c: float) -> float:
    """Damping ratio of the lowest mode with bearing dampers c on ``rows`` (one axis)."""
    pc = c * sum(np.outer(phi[r], phi[r]) for r in rows)
    n = len(w2)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(w2), -pc]])
    lam = np.linalg.eigvals(a)
    lam = lam[lam.imag > 1e-9]
    low = lam[np.argmin(np.abs(lam))]
    return float(-low.real / abs(low))


@lru_cache(maxsize=8)
def bearing_damping(name: str, ro: RotorParams) -> tuple[float, float]:
    """Bearing damping (cxx, cyy) in N s/m giving the rig's first-mode damping ratio per axis.

    Target: the Jeffcott rig's xi = d / (2 sqrt(K' M)) (eq. 29). xi(c) of the first mode rises,
    peaks (the damper then pins the bearing) and falls; c is found by bisection on the rising
    branch, or is the peak where the target lies above it (docs/simulator-ross.md "Damping").
    """
    kb = tuple(ro.k_bearing)
    lat, w2, phi = _modes(build_rotor(name, ro, kb, kb, (0.0, 0.0), (0.0, 0.0)))
    keep = w2 < (2 * math.pi * MODE_CUTOFF_HZ) ** 2
    w2, phi = w2[keep], phi[:, keep]
    out = []
    for axis in (0, 1):
        own = np.abs(phi[lat % 6 == axis]).sum(0) > np.abs(phi[lat % 6 == 1 - axis]).sum(0)
        rows = [np.searchsorted(lat, 6 * n + axis) for n in (BEARING_A, BEARING_B)]
        args = (w2[own], phi[:, own], rows)
        grid = np.geomspace(1e-2, 1e4, 61) * ro.mass_kg * math.sqrt(w2[own][0])
        xis = np.array([_first_xi(*args, c) for c in grid])
        top = int(np.argmax(xis))
        target = damping_ratio(ro, axis)
        if xis[top] <= target:
            out.append(float(grid[top]))
            continue
        j = int(np.searchsorted(xis[:top + 1], target))
        lo, hi = grid[j - 1], grid[j]
        for _ in range(30):
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if _first_xi(*args, mid) < target else (lo, mid)
        out.append(math.sqrt(lo * hi))
    return tuple(out)


@dataclass(frozen=True)
class ModalModel:
    """Modal model: q'' + (c0 + W g) q' + k q = b^T f + gravity, y_points = b q (SI units).

    ``freqs_hz``: the undamped non-rotating frequencies kept; ``gravity``: the modal weight.
    """

    freqs_hz: np.ndarray
    k: np.ndarray
    c0: np.ndarray
    g: np.ndarray
    b: np.ndarray
    gravity: np.ndarray

    def c(self, speed: float) -> np.ndarray:
        """Damping plus gyroscopic matrix at shaft speed W (rad/s)."""
        return self.c0 + speed * self.g

    def static(self, f_points: np.ndarray) -> np.ndarray:
        """Modal static deflection under the weight plus point forces (8,): k^-1 (g + b^T f)."""
        return np.linalg.solve(self.k, self.gravity + self.b.T @ f_points)


@lru_cache(maxsize=64)
def modal_model(name: str, ro: RotorParams, kb_a: tuple[float, float],
                kb_b: tuple[float, float], cb_a: tuple[float, float],
                cb_b: tuple[float, float]) -> ModalModel:
    """Reduced model of ``build_rotor`` (cached: one ROSS build per rig and bearing set)."""
    rotor = build_rotor(name, ro, kb_a, kb_b, cb_a, cb_b)
    lat, w2, phi = _modes(rotor)
    keep = np.sqrt(np.maximum(w2, 0.0)) / (2 * math.pi) < MODE_CUTOFF_HZ
    phi = phi[:, keep]
    sub = np.ix_(lat, lat)
    rows = [np.searchsorted(lat, 6 * n + a) for n in POINTS for a in (0, 1)]
    ys = [np.searchsorted(lat, 6 * n + 1) for n in range(len(rotor.nodes))]
    weight = -ro.gravity * rotor.M()[sub][:, ys].sum(axis=1)
    parts = [phi.T @ rotor.K(0.0)[sub] @ phi, phi.T @ rotor.C(0.0)[sub] @ phi,
             phi.T @ rotor.G()[sub] @ phi, phi[rows], phi.T @ weight]
    for a in parts:
        a.setflags(write=False)
    return ModalModel(np.sqrt(w2[keep]) / (2 * math.pi), *parts)
