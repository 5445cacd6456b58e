"""Far-field benchmark: the paper's mesh (DEM box 4 m, far field 6 m thick, l = 0.5 m).

    python benchmarks/farfield.py --json

Prints {"elements", "nodes", "dofs", "mesh_seconds", "assembly_seconds", "stable_dt",
"stable_dt_over_h_cp", "step_ms", "fd": {the same for the FD backend}, "rows": [wave-speed
error against element size, both backends]}: run time
against error for the resolution knob h (a P pulse of 20 ms between receivers 20 m apart
in a roller column: the error of the time of flight of the pulse peak, located to a
fraction of a step by a parabola, and the L2 error of the velocity at 10 m against the
1-D solution).
Targets (issue 4): assembly under 5 s, one step under 5 ms.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np


def paper_mesh_timings(scheme: str = "fe") -> dict:
    from rockimpact import ElasticMaterial
    from rockimpact.farfield.absorbing import LysmerKuhlemeyer
    from rockimpact.farfield.mesh import build_far_field_mesh
    from rockimpact.farfield.solver import ElasticFD, ElasticFE

    mat = ElasticMaterial(100e6, 0.25, 1720.0)
    t0 = time.perf_counter()
    mesh = build_far_field_mesh(4.0, 4.0, 0.5, thickness=6.0)
    t1 = time.perf_counter()
    fe = {"fe": ElasticFE, "fd": ElasticFD}[scheme](mesh, mat, absorber=LysmerKuhlemeyer())
    t2 = time.perf_counter()
    dt = fe.stable_time_step()
    t3 = time.perf_counter()
    fe.u[:] = np.random.default_rng(0).normal(size=fe.n_dofs) * 1e-6
    for _ in range(10):
        fe.advance(0.9 * dt)
    t4 = time.perf_counter()
    steps = 200
    for _ in range(steps):
        fe.advance(0.9 * dt)
    t5 = time.perf_counter()
    return {"scheme": scheme, "elements": mesh.n_elements, "nodes": mesh.n_nodes, "dofs": fe.n_dofs,
            "mesh_seconds": t1 - t0, "assembly_seconds": t2 - t1, "stable_dt": dt,
            "stable_dt_seconds": t3 - t2, "stable_dt_over_h_cp": dt * mat.p_wave_speed / 0.5,
            "step_seconds": (t5 - t4) / steps, "step_ms": (t5 - t4) / steps * 1e3}


def peak_time(t, signal):
    """Time of the largest |signal|, refined by a parabola through its three samples."""
    k = int(np.argmax(np.abs(signal)))
    if 0 < k < len(t) - 1:
        y0, y1, y2 = np.abs(signal[k - 1:k + 2])
        shift = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
        return t[k] + shift * (t[k + 1] - t[k])
    return t[k]


def wave_speed_error(h: float, scheme: str = "fe", duration: float = 0.02) -> dict:
    from rockimpact import ElasticMaterial
    from rockimpact.farfield.absorbing import LysmerKuhlemeyer
    from rockimpact.farfield.mesh import build_column_mesh
    from rockimpact.farfield.solver import ElasticFD, ElasticFE
    from rockimpact.roles import NodalLoads

    mat = ElasticMaterial(100e6, 0.25, 1720.0)
    col = build_column_mesh(60.0, h)
    fe = {"fe": ElasticFE, "fd": ElasticFD}[scheme](col, mat, absorber=LysmerKuhlemeyer())
    fe.fix_dofs(fe.dofs_of(np.arange(col.n_nodes), (0, 1)))
    p = col.mesh.p
    axis = (np.abs(p[0]) + np.abs(p[1])) < 1e-9
    rec = [int(np.flatnonzero(axis & (np.abs(p[2] - z) < 1e-9))[0]) for z in (-10.0, -30.0)]
    top = col.boundary_nodes("top")
    dt = 0.9 * fe.stable_time_step()
    t0 = time.perf_counter()
    hist = []
    while fe.time < 0.3:
        s = np.sin(np.pi * fe.time / duration) ** 2 if fe.time < duration else 0.0
        fe.advance(dt, NodalLoads(top, np.tile([0.0, 0.0, -1e4 * s / len(top)], (len(top), 1))))
        hist.append((fe.time, fe.v[3 * rec[0] + 2], fe.v[3 * rec[1] + 2]))
    hist = np.array(hist)
    speed = 20.0 / (peak_time(hist[:, 0], hist[:, 2]) - peak_time(hist[:, 0], hist[:, 1]))
    # the 1-D solution at 10 m: v = -sigma(t - d/c_p) / (rho c_p), v at the half step
    tau = hist[:, 0] - 0.5 * dt - 10.0 / mat.p_wave_speed
    sigma = np.where((tau > 0) & (tau < duration), 1e4 / h**2 * np.sin(np.pi * tau / duration) ** 2, 0.0)
    exact = -sigma / (mat.density * mat.p_wave_speed)
    l2 = float(np.linalg.norm(hist[:, 1] - exact) / np.linalg.norm(exact))
    return {"scheme": scheme, "element_size": h, "p_wave_speed": speed,
            "relative_error": abs(speed - mat.p_wave_speed) / mat.p_wave_speed,
            "waveform_l2_error": l2,
            "steps": fe.steps, "seconds": time.perf_counter() - t0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    out = paper_mesh_timings("fe")
    out["fd"] = paper_mesh_timings("fd")
    out["rows"] = [wave_speed_error(h, s) for s in ("fe", "fd") for h in (2.0, 1.0, 0.5, 0.25)]
    print(json.dumps(out) if args.json else json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
