"""Build the simulator's rigs in ROSS and pin its numbers (tests/data/ross_jeffcott.json).

Run:  python tests/data/ross_jeffcott.py [--out tests/data/ross_jeffcott.json]
Needs ``ross-rotordynamics`` (2.3.0 was used; pin plotly<6, pandas<3: the `ross` extra). The rotor is the
Jeffcott rotor of Bai et al. (2000) Fig. 3 with the parameters of ``host/sim/rigs.py``:
a massless steel shaft (density 1e-3 kg/m^3, 8 Timoshenko elements), the disc mass M at
midspan, two identical bearings (kxx = K1, kyy = K2, no damping) and the disc damping d as a
damper element to ground at the disc. ROSS is an independent finite-element code, so its
first two natural frequencies, damping ratios and the 1X unbalance response at the disc are an
oracle for the simulator (tests/test_sim_ross.py).
"""

import argparse
import datetime
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from host.sim.rigs import RIGS  # noqa: E402

N_ELEMENTS = 8
UNBALANCE_KGM = 1e-4


def build_rotor(rs, rig):
    """The rig as a ROSS rotor (massless shaft, disc at the middle node)."""
    ro = rig.rotor
    steel = rs.Material(name="steel_massless", rho=1e-3, E=ro.e_modulus_pa, G_s=81.2e9)
    length = ro.span_m / N_ELEMENTS
    shaft = [rs.ShaftElement(L=length, idl=0.0, odl=ro.shaft_d_m, material=steel,
                             shear_effects=True, rotary_inertia=True, gyroscopic=True)
             for _ in range(N_ELEMENTS)]
    mid = N_ELEMENTS // 2
    disc = [rs.DiskElement(n=mid, m=ro.mass_kg, Id=1e-6, Ip=2e-6)]
    k1, k2 = ro.k_bearing
    bearings = [rs.BearingElement(n=0, kxx=k1, kyy=k2, cxx=0.0, cyy=0.0),
                rs.BearingElement(n=N_ELEMENTS, kxx=k1, kyy=k2, cxx=0.0, cyy=0.0),
                rs.BearingElement(n=mid, kxx=0.0, kyy=0.0, cxx=ro.damping[0],
                                  cyy=ro.damping[1], tag="disc_damper")]
    return rs.Rotor(shaft, disc, bearings), mid


def ross_numbers(rs):
    """Modal and unbalance-response numbers for every rig, as a JSON-ready dict."""
    out = {}
    for name, rig in RIGS.items():
        rotor, mid = build_rotor(rs, rig)
        omega = rig.speed_rad_s
        modal = rotor.run_modal(speed=0.0, num_modes=12, sparse=False)
        resp = rotor.run_unbalance_response(node=mid, unbalance_magnitude=UNBALANCE_KGM,
                                            unbalance_phase=0.0, frequency=[omega])
        dof = 6 * mid
        y1, y2 = resp.forced_resp[dof, 0], resp.forced_resp[dof + 1, 0]
        out[name] = {
            "inputs": {"mass_kg": rig.rotor.mass_kg, "k_shaft": rig.rotor.k_shaft,
                       "k_bearing": list(rig.rotor.k_bearing),
                       "damping": list(rig.rotor.damping), "speed_rad_s": omega,
                       "unbalance_kgm": UNBALANCE_KGM, "shaft_d_m": rig.rotor.shaft_d_m,
                       "span_m": rig.rotor.span_m},
            "wn_rad_s": [float(w) for w in modal.wn[:2]],
            "damping_ratio": [float(z) for z in modal.damping_ratio[:2]],
            "unbalance_1x_m": [abs(complex(y1)), abs(complex(y2))],
            "unbalance_1x_phase_rad": [math.atan2(complex(y1).imag, complex(y1).real),
                                       math.atan2(complex(y2).imag, complex(y2).real)],
        }
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(__file__).with_suffix(".json")))
    args = parser.parse_args()
    import ross as rs
    table = {"provenance": {"tool": "ross-rotordynamics", "version": rs.__version__,
                            "script": "tests/data/ross_jeffcott.py",
                            "date": datetime.date.today().isoformat(),
                            "convention": "ROSS forcing Fx = U W^2 cos(Wt), "
                                          "Fy = U W^2 sin(Wt); phase of x(t) = Re(X e^{iWt})"},
             "rigs": ross_numbers(rs)}
    Path(args.out).write_text(json.dumps(table, indent=2) + "\n")
    print(json.dumps(table, indent=2))


if __name__ == "__main__":
    main()
