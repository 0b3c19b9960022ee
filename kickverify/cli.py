"""The ``kickverify`` command.

Errors a user can cause end as one line on stderr and exit status 2; a traceback is a bug.
"""

from __future__ import annotations

import argparse
import json
import sys

from kickverify.errors import KickverifyError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, status 2, no usage dump
        self.exit(EXIT_USAGE, f"kickverify: error: {message} (see 'kickverify {self.prog.split()[-1]} --help')\n")


def _fmt_limit(x: float) -> str:
    return "inf" if x == float("inf") else ("-inf" if x == float("-inf") else f"{x:.3f}")


def print_robot(summary: dict) -> None:
    s = summary
    print(f"robot {s['name']}  ({s['description']})")
    print(f"  degrees of freedom   {s['dof']} ({'floating base + ' if s['floating_base'] else ''}{len(s['joints'])} joints)")
    print(f"  total mass           {s['total_mass_kg']:.3f} kg")
    print(f"  height               {s['height_m']:.3f} m (straight legs, top of collision shapes)")
    com = s["com_stance_m"]
    print(f"  CoM, stance pose     ({com[0]:+.4f}, {com[1]:+.4f}, {com[2]:.4f}) m (soles on the floor)")
    print(f"  kicking leg          {', '.join(s['kick_leg']['joints'])}")
    print(f"  leg inertia about the hip pitch axis, stance: {s['leg_inertia_hip_kgm2']:.4f} kg m^2 "
          f"(links), {s['leg_inertia_hip_with_rotors_kgm2']:.4f} kg m^2 with reflected rotor inertia")
    print("  joints (independent coordinates)")
    print(f"    {'name':24s} {'lower':>8s} {'upper':>8s} {'stance':>8s} {'vel rad/s':>10s} {'torque N m':>11s}")
    for j in s["joints"]:
        print(f"    {j['name']:24s} {_fmt_limit(j['lower']):>8s} {_fmt_limit(j['upper']):>8s} {j['stance']:8.3f} "
              f"{j['velocity_limit']:10.2f} {j['torque_limit']:11.2f}")
    print("  actuators (torque falls linearly from stall at rest to 0 at no-load speed)")
    print(f"    {'name':24s} {'motors':>6s} {'stall N m':>9s} {'no-load rad/s':>13s} {'rotor kg m^2':>12s}  drives")
    for a in s["actuators"]:
        drives = " + ".join(f"{c:g}*{n}" if c != 1 else n for n, c in a["drives"].items())
        print(f"    {a['name']:24s} {a['motors']:6d} {a['stall_torque_nm']:9.2f} {a['no_load_speed_rad_s']:13.2f} "
              f"{a['rotor_inertia_kgm2']:12.4f}  {drives}")


def cmd_robot_show(args) -> int:
    from kickverify.robot import load_robot

    summary = load_robot(args.robot).summary()
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print_robot(summary)
    return 0


def cmd_report(args) -> int:
    from kickverify.reports import run_report

    run_report(robot=args.robot, spec=args.spec, out=args.out, progress=not args.quiet)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="kickverify", description="Optimal-control verifier for humanoid soccer kicks.")
    sub = p.add_subparsers(dest="command", parser_class=_Parser, required=True)

    robot = sub.add_parser("robot", help="robot models")
    rsub = robot.add_subparsers(dest="robot_command", parser_class=_Parser, required=True)
    show = rsub.add_parser("show", help="print a robot's summary")
    show.add_argument("robot", help="built-in name (op2x) or robot TOML file")
    show.add_argument("--json", action="store_true", help="machine-readable output")
    show.set_defaults(func=cmd_robot_show)

    rep = sub.add_parser("report", help="run the whole chain and write the comparison report")
    rep.add_argument("--robot", default="op2x", help="built-in name or robot TOML (default op2x)")
    rep.add_argument("--spec", default=None, help="kick spec TOML (default: the robot's defaults)")
    rep.add_argument("--out", default="report", help="output directory (default ./report)")
    rep.add_argument("--quiet", action="store_true", help="no progress on the terminal")
    rep.set_defaults(func=cmd_report)

    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KickverifyError as exc:
        print(f"kickverify: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("kickverify: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
