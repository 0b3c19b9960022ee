"""Measurement: how far MuJoCo's soft friction lets a loaded sole creep under a tangential load far
inside its friction cone, with the replay's solver options (elliptic cone, implicitfast, 1 ms),
and what ``noslip_iterations`` and ``impratio`` do to it. Not a test: it measures, it asserts
nothing.

A box of the G1's box sole (half size 0.085 x 0.03 x 0.005 m, examples/g1.toml [feet]) carries the
G1's 33 kg on the default floor (MuJoCo's default solref/solimp, friction 1). After 1 s of
settling, a constant yaw moment M_z or a horizontal force F_x acts on it for ``--seconds``; the
figure is the yaw angle or the displacement at the end. The sole's torsional capacity with four
corner contacts is about mu F_z r_corner = 1 x 324 N x 0.09 m = 29 N m and its sliding capacity
324 N: every load below those would leave a Coulomb contact at rest. Soft contacts instead creep
at a rate proportional to the load, which is what a standing replay's support-foot slip picks up
while the plan rides its yaw-moment limit (README, issue 11).

    .venv/bin/python bench/bench_creep.py [--seconds 2] [--json]
"""

from __future__ import annotations

import argparse
import json

import mujoco
import numpy as np

XML = """<mujoco><option timestep="0.001" cone="elliptic" integrator="implicitfast" {opt}/>
<worldbody><geom name="floor" type="plane" size="5 5 0.1"/>
<body name="sole" pos="0 0 0.005"><freejoint/><geom type="box" size="0.085 0.03 0.005" mass="1"/>
<body pos="0 0 0.5"><geom type="sphere" size="0.05" mass="32"/></body></body></worldbody></mujoco>"""


def creep(opt: str, moment_z: float = 0.0, force_x: float = 0.0, seconds: float = 2.0) -> dict:
    m = mujoco.MjModel.from_xml_string(XML.format(opt=opt))
    d = mujoco.MjData(m)
    for _ in range(1000):
        mujoco.mj_step(m, d)
    q0 = d.qpos.copy()
    for _ in range(int(round(seconds / m.opt.timestep))):
        d.xfrc_applied[1, 5] = moment_z
        d.xfrc_applied[1, 0] = force_x
        mujoco.mj_step(m, d)
    yaw = 2.0 * np.arctan2(d.qpos[6], d.qpos[3])
    return dict(yaw_deg=float(np.degrees(yaw)), dx_mm=float(1000.0 * (d.qpos[0] - q0[0])), contacts=int(d.ncon))


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=float, default=2.0)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args()
    rows = []
    for name, opt in (("default (the replay's)", ""), ("impratio 10", 'impratio="10"'),
                      ("noslip_iterations 10", 'noslip_iterations="10"')):
        for mz in (1.0, 2.5):
            rows.append(dict(options=name, load=f"M_z {mz:g} N m", **creep(opt, moment_z=mz, seconds=args.seconds)))
        for fx in (50.0, 150.0):
            rows.append(dict(options=name, load=f"F_x {fx:g} N", **creep(opt, force_x=fx, seconds=args.seconds)))
    out = dict(seconds=args.seconds, mass_kg=33.0, rows=rows)
    if args.json:
        print(json.dumps(out))
        return
    print(f"a 33 kg box sole under a constant load for {args.seconds:g} s (MuJoCo {mujoco.__version__})")
    for r in rows:
        print(f"  {r['options']:24s} {r['load']:12s} yaw {r['yaw_deg']:+8.3f} deg   x {r['dx_mm']:+8.3f} mm")


if __name__ == "__main__":
    main()
