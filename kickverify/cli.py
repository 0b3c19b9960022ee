"""The ``kickverify`` command.

Errors a user can cause end as one line on stderr and exit status 2; a traceback is a bug.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from kickverify.errors import KickverifyError
from kickverify.ocp import STARTS

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, status 2, no usage dump
        words = self.prog.split()   # "kickverify" or "kickverify solve"
        self.exit(EXIT_USAGE, f"kickverify: error: {message} (see '{' '.join(['kickverify', *words[1:]])} --help')\n")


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
    for note in s.get("notes", []):
        print(f"  note: {note}")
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


def _spec_from_args(args):
    from kickverify.spec import load_spec

    spec = load_spec(args.spec)
    return spec.with_overrides(ball_distance=args.ball_distance, ball_radius=args.ball_radius,
                               hip_height=args.hip_height, omega_kick=args.omega, torque_hip=args.torque,
                               inertia_leg=args.inertia, theta_ext=args.theta_ext)


def _add_robot_spec(p) -> None:
    p.add_argument("--robot", default="op2x", help="built-in name (op2x, the default) or robot TOML file")
    p.add_argument("--spec", default=None, help="kick spec TOML ([kick] table; default: the robot's defaults)")


def _add_spec_flags(p) -> None:
    _add_robot_spec(p)
    p.add_argument("--ball-distance", type=float, help="x_b, m: toe contact point to ball centre")
    p.add_argument("--ball-radius", type=float, help="r_b, m")
    p.add_argument("--hip-height", type=float, help="z_h, m")
    p.add_argument("--omega", type=float, help="omega_k, rad/s")
    p.add_argument("--torque", type=float, help="tau_h, N m")
    p.add_argument("--inertia", type=float, help="I_l, kg m^2")
    p.add_argument("--theta-ext", type=float, help="theta_ext, rad")


def print_analytic(f: dict) -> None:
    print("analytic maximum-impulse kick (Ficht & Behnke 2024)")
    print(f"  {'phase':10s} {'angle (rad)':>22s} {'duration (s)':>13s}")
    print(f"  {'prepare':10s} {'theta_pre = ' + format(f['theta_pre'], '+.4f'):>22s} {f['t_pre']:13.4f}   ({f['prepare_case']})")
    print(f"  {'swing':10s} {'theta_k = ' + format(f['theta_kick'], '+.4f'):>22s} {f['t_swing']:13.4f}   (theta_sw = {f['theta_swing']:.4f})")
    print(f"  {'continue':10s} {'theta_ret = ' + format(f['theta_ret'], '+.4f'):>22s} {f['t_ext']:13.4f}")
    print(f"  {'return':10s} {'theta_post = ' + format(f['theta_post'], '+.4f'):>22s} {f['t_ret']:13.4f}")
    print(f"  t_k = {f['t_kick']:.4f} s, f_g = {f['f_gait']:.4f} Hz, impact at {f['t_impact']:.4f} s")
    print(f"  omega_k = {f['omega_kick']:.4f} rad/s, alpha_k = {f['alpha_kick']:.3f} rad/s^2, tau_h = {f['torque_hip']:.3f} N m")
    print(f"  I_l = {f['inertia_leg']:.4f} kg m^2 used; full model {f['inertia_leg_full']:.4f} (links + rotors), "
          f"links only {f['inertia_leg_links']:.4f}, five-mass {f['inertia_leg_five_mass']:.4f}")
    print(f"  theta_k by eq (1) as read: {f['theta_kick_paper']:.4f} rad (exact contact angle used)")
    print(f"  foot speed at impact {f['impact_foot_speed']:.4f} m/s along the kick")
    if f.get("turn_time"):
        print(f"  aimed at {f['kick_direction_deg']:+.1f} deg with {f['kicking_foot']}: the eq-(10) circle's plane turned "
              f"about the vertical; a turn of {f['turn_time']:.2f} s to its start before the phases (times above "
              f"count from there) and back after them")
    for k, why in f["defaults_used"].items():
        print(f"  default {k}: {why}")


def print_group(f: dict) -> None:
    print("improved analytic kick, group law: every actuator group on its own envelope law (README 'The improved "
          "design', kickverify.analytic.group)")
    print(f"  {'phase':10s} {'duration (s)':>13s}")
    print(f"  {'prepare':10s} {f['t_pre']:13.4f}   (rest to rest, {f['prepare_via_line']})")
    print(f"  {'swing':10s} {f['t_swing']:13.4f}   (W = {', '.join(format(w, '+.3f') for w in f['group_W'])} rad/s, "
          f"T = {', '.join(format(t, '.4f') for t in f['group_T'])} s)")
    print(f"  {'continue':10s} {f['t_ext']:13.4f}   (theta_ext = {f['theta_ext']:.3f} rad along the impact velocity, "
          f"alpha_c = {f['alpha_continue']:.3f} rad/s^2)")
    brake = (f"every group brakes on its own to rest in {', '.join(format(t, '.4f') for t in f['brake_times'])} s"
             if f["brake_law"] == "group" else
             f"brake along the impact velocity to rest in {f['brake_times'][0]:.4f} s")
    print(f"  {'return':10s} {f['t_ret']:13.4f}   ({brake}, then rest to rest back to the stance, {f['return_via_line']})")
    print(f"  t_k = {f['t_kick']:.4f} s, impact at {f['t_impact']:.4f} s; group speeds at impact "
          f"{', '.join(format(w, '+.3f') for w in f['group_speeds_kick'])} rad/s"
          + (f" (W scaled by {f['speed_scale']:.5f} to keep every envelope between the NLP's samples)"
             if f["speed_scale"] < 1.0 else ""))
    print(f"  started from the line law's swing (omega_k = {f['line_omega_kick']:.4f} rad/s, impact placed by "
          f"'{f['impact']}', {f['lines_evaluated']} lines evaluated); NLP {f['nlp_iterations']} iterations")
    print(f"  foot speed at impact {f['impact_foot_speed']:.4f} m/s along the kick; ball exit speed "
          f"{f['ball_exit_speed']:.4f} m/s along the kick, distance {f['distance']:.3f} m (impact model, closed form)")
    if f.get("kick_direction_deg"):
        print(f"  aimed at {f['kick_direction_deg']:+.1f} deg with {f['kicking_foot']}; the ball leaves at "
              f"{f['launch_direction_deg']:+.2f} deg (impact model)")
    if f["ignored"]:
        print(f"  not used by this design: {', '.join(f['ignored'])}")


def print_improved(f: dict) -> None:
    if f.get("swing_law") == "group":
        return print_group(f)
    print("improved analytic kick (envelope swing law, the leg's own geometry; README 'The improved design')")
    print(f"  {'phase':10s} {'angle (rad)':>22s} {'duration (s)':>13s}")
    print(f"  {'prepare':10s} {'theta_pre = ' + format(f['theta_pre'], '+.4f'):>22s} {f['t_pre']:13.4f}   "
          f"(knee {f['knee_pre']:+.4f} rad{', by the swing line' if f['prepare_via_line'] is True else ', lifted first' if f['prepare_via_line'] == 'lift' else ''})")
    print(f"  {'swing':10s} {'theta_k = ' + format(f['theta_kick'], '+.4f'):>22s} {f['t_swing']:13.4f}   "
          f"(theta_sw = {f['theta_swing']:.4f}, knee {f['knee_kick']:+.4f} rad)")
    print(f"  {'continue':10s} {'theta_ret = ' + format(f['theta_ret'], '+.4f'):>22s} {f['t_ext']:13.4f}   "
          f"(alpha_c = {f['alpha_continue']:.3f} rad/s^2)")
    print(f"  {'return':10s} {'theta_post = ' + format(f['theta_post'], '+.4f'):>22s} {f['t_ret']:13.4f}   "
          f"(brake {f['alpha_brake']:.1f} rad/s^2, then back to the stance)")
    print(f"  t_k = {f['t_kick']:.4f} s, f_g = {f['f_gait']:.4f} Hz, impact at {f['t_impact']:.4f} s")
    print(f"  swing law: omega_inf = {f['omega_inf']:.4f} rad/s, T = {f['time_constant']:.5f} s; "
          f"omega_k = {f['omega_kick']:.4f} rad/s at impact")
    print(f"  knee line: k_c = {f['knee_offset']:+.4f} rad, kappa = {f['knee_rate']:+.4f} rad/rad "
          f"(impact placed by '{f['impact']}', {f['lines_evaluated']} lines evaluated)")
    print(f"  foot speed at impact {f['impact_foot_speed']:.4f} m/s along the kick; ball exit speed "
          f"{f['ball_exit_speed']:.4f} m/s along the kick, distance {f['distance']:.3f} m (impact model, closed form)")
    if f.get("turn"):
        turn = ", ".join(f"{name} {value:+.4f}" for name, value in f["turn"].items())
        print(f"  aimed at {f['kick_direction_deg']:+.1f} deg with {f['kicking_foot']}: turned by {turn} rad "
              f"(the prepare turns the leg, the return turns it back); the ball leaves at "
              f"{f['launch_direction_deg']:+.2f} deg (impact model)")
    if f["ignored"]:
        print(f"  not used by this design: {', '.join(f['ignored'])}")


def cmd_analytic(args) -> int:
    from kickverify.io import check_writable_file
    from kickverify.robot import load_robot

    if args.out:
        check_writable_file(args.out)
    if args.design == "improved":
        paper_only = [flag for flag, value in (("--omega", args.omega), ("--torque", args.torque),
                                                ("--inertia", args.inertia), ("--hip-height", args.hip_height))
                      if value is not None]
        if paper_only:
            from kickverify.errors import SpecError

            raise SpecError(f"{', '.join(paper_only)} {'applies' if len(paper_only) == 1 else 'apply'} to the paper's design only: the improved design takes "
                            "its swing from the actuators' envelope and its path from the leg; drop them or use --design paper")
    elif args.swing_law is not None:
        from kickverify.errors import SpecError

        raise SpecError("--swing-law applies to --design improved only (the paper's swing is its constant torque); "
                        "drop it or add --design improved")
    elif args.impact is not None:
        from kickverify.errors import SpecError

        raise SpecError("--impact applies to --design improved only (the paper meets the ball at the first contact "
                        "of its eq-(10) circle)")
    robot = load_robot(args.robot)
    spec = _spec_from_args(args).with_overrides(kick_direction_deg=args.direction)
    robot = _kicking_leg(robot, spec, args.leg, quiet=args.json)
    if args.design == "improved":
        from kickverify.analytic.improved import DEFAULT_IMPACT
        from kickverify.analytic.improved import generate as generate_improved

        kick = generate_improved(robot, spec, impact=args.impact or DEFAULT_IMPACT, swing_law=args.swing_law or "auto")
        figures = kick.figures()
    else:
        from kickverify.analytic import generate

        kick = generate(robot, spec)
        figures = kick.figures()
        figures["inertia_leg"] = kick.plan.inertia_leg
    if args.out:
        kick.trajectory.save(args.out)
        figures["trajectory_file"] = args.out
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        (print_improved if args.design == "improved" else print_analytic)(figures)
        if args.out:
            print(f"  trajectory written to {args.out} ({len(kick.trajectory.t)} samples)")
    return 0


def solve_summary(robot, spec, objective, knots, progress=None, starts=STARTS, solver="ipopt", compiled=None,
                  mode="fixed-trunk", envelope_margin=None, plane="auto", max_cpu_s=None) -> dict:
    """The OCP (best of its starts), the analytic kick of the same spec, their audits and the gap
    (analytic/optimal): both kicks through the study's chain (study.compare.run_chain, no replay;
    the optimum is made first and must be, the analytic kick may fail with its reason)."""
    from kickverify.study import compare

    chain = compare.run_chain(robot, spec, kicks=(objective, "analytic"), modes=(), required=(objective,),
                              solve_options=dict(knots=knots, progress=progress, starts=starts, solver=solver,
                                                 compiled=compiled, mode=mode, envelope_margin=envelope_margin,
                                                 plane=plane, max_cpu_s=max_cpu_s))
    sol, opt_audit = chain.solutions[objective], chain.audits[objective]
    # the numeric impact check models the fixed-trunk leg; a standing optimum has its contact figures
    opt_imp = chain.impacts.get(objective) if mode == "fixed-trunk" else None
    out = dict(sol.stats.to_dict(), objective=objective, impact_foot_speed=sol.impact_foot_speed,
               ball_exit_speed=sol.ball_exit_speed, distance=sol.distance,
               launch_velocity=[float(x) for x in sol.launch_velocity], edge_offset=sol.edge_offset,
               effective_mass=sol.effective_mass, t_impact=sol.t_impact,
               t_kick=sol.t_kick, max_torque_over_envelope=opt_audit.max_usage, feasible=opt_audit.feasible,
               failed_checks=[c.name for c in opt_audit.failed()],
               ball_exit_speed_numeric=opt_imp.ball_exit_speed if opt_imp is not None else None,
               starts=sol.starts, starts_agreed=sum(bool(s["agreed"]) for s in sol.starts), mode=mode,
               kick_direction_deg=spec.kick_direction_deg,
               launch_direction_deg=math.degrees(math.atan2(sol.launch_velocity[1], sol.launch_velocity[0])),
               plane="sagittal" if sol.trajectory.parameters.get("sagittal", True) else "3d")
    if mode == "standing":
        from kickverify.ocp.standing import contact_figures

        out["contact"] = contact_figures(robot, sol.trajectory)
        for key in ("min_cop_margin_m", "max_friction_ratio", "min_normal_force_n"):  # issue 11's figures, on top too
            out[key] = out["contact"][key]
    kick = chain.analytic
    if kick is None:
        out["analytic"] = None
        out["analytic_error"] = chain.skipped["analytic"]
        out["ratio"] = None
        return out, sol
    a_audit, a_imp = chain.audits["analytic"], chain.impacts["analytic"]
    out["analytic"] = dict(impact_foot_speed=kick.trajectory.impact_foot_speed, ball_exit_speed=a_imp.ball_exit_speed,
                           distance=a_imp.distance,
                           effective_mass=a_imp.effective_mass, t_impact=kick.plan.t_impact, t_kick=kick.plan.t_kick,
                           max_torque_over_envelope=a_audit.max_usage, feasible=a_audit.feasible,
                           failed_checks=[c.name for c in a_audit.failed()])
    key = {"foot-speed": "impact_foot_speed", "ball-speed": "ball_exit_speed", "distance": "distance",
           "min-time": "t_impact"}[objective]
    out["ratio"] = out["analytic"][key] / out[key] if out[key] else None
    return out, sol


def print_solve(s: dict) -> None:
    print(f"kick OCP ({s['objective']}): {s['status']} in {s['iterations']} iterations, {s['solve_time_s']:.2f} s "
          f"(+{s['build_time_s']:.2f} s to build), {s['knots']} intervals, {s.get('solver', 'ipopt')}"
          f"{' (compiled)' if s.get('compiled') else ''}")
    print(f"  constraint violation {s['constraint_violation']:.1e}; numeric Pinocchio: dynamics defect "
          f"{s['max_dynamics_defect']:.1e} N m, interval forward-simulation defect {s['max_integration_defect']:.1e}")
    a = s.get("analytic")
    rows = [("impact foot speed (m/s)", "impact_foot_speed"), ("ball exit speed, along the kick (m/s)", "ball_exit_speed"),
            ("ball distance, closed form (m)", "distance"),
            ("effective mass (kg)", "effective_mass"), ("time to impact (s)", "t_impact"), ("kick time t_k (s)", "t_kick"),
            ("peak torque / envelope", "max_torque_over_envelope")]
    print(f"  {'':38s} {'optimal':>10s} {'analytic':>10s} {'analytic/optimal':>17s}")
    for label, key in rows:
        o = s[key]
        if a:
            r = a[key] / o if o else float("nan")
            print(f"  {label:38s} {o:10.4f} {a[key]:10.4f} {r:17.3f}")
        else:
            print(f"  {label:38s} {o:10.4f} {'-':>10s}")
    print(f"  within every limit: optimal {'yes' if s['feasible'] else 'NO: ' + ', '.join(s['failed_checks'])}", end="")
    print(f"; analytic {'yes' if a['feasible'] else 'no: ' + ', '.join(a['failed_checks'])}" if a else "")
    if not a:
        print(f"  analytic kick: {s['analytic_error']}")
    if s.get("ratio") is not None:
        print(f"  ratio for the objective (analytic/optimal): {s['ratio']:.3f}"
              + (" (the analytic kick's plan assumes the trunk fixed)" if s.get("mode") == "standing" else ""))
    c = s.get("contact")
    if c:
        print(f"  support foot: normal force >= {c['min_normal_force_fraction']:.2f} of the weight, friction ratio <= "
              f"{c['max_friction_ratio']:.2f} (mu {c['friction_coefficient']:.2f}), centre of pressure >= "
              f"{c['min_cop_margin_m'] * 1000:.1f} mm inside the sole, yaw moment <= {c['max_yaw_moment_over_limit']:.2f} "
              "of its limit")
    starts = ", ".join(f"{r['start']} {'%.4f' % r['figure'] if r['figure'] is not None else 'failed'}"
                       for r in s["starts"])
    print(f"  starts: {starts}; {s['starts_agreed']} of {len(s['starts'])} agree within 0.5 % of the best")
    gap = s.get("ball_gap_before_impact_m")
    if gap is not None and math.isfinite(gap) and gap < 0:
        print(f"  WARNING: the kicking foot passes {-gap * 1000:.0f} mm through the ball before the impact (the OCP "
              "places the ball at the impact only): the replay will meet the ball earlier than planned")
    if s.get("plane") == "3d" or s.get("kick_direction_deg"):
        print(f"  3-D kick aimed at {s['kick_direction_deg']:+.1f} deg: the ball leaves at {s['launch_direction_deg']:+.2f} deg")
    off = _launch_off_aim(s)
    if off is not None:
        print(f"  WARNING: the impact model sends the ball {off:+.1f} deg off the kick direction (launch velocity "
              f"{', '.join(f'{x:.2f}' for x in s['launch_velocity'])} m/s): the foot meets the ball off its centre line, "
              "and the objective's figures are its components along the kick")
    if s.get("refinement_failed"):
        print(f"  WARNING: refining this optimum did not converge ({s['refinement_failed'][:160]}); shown is the "
              f"{s['knots']}-interval optimum, relative interval defect {s['relative_integration_defect']:.3f} "
              "(--max-cpu gives IPOPT more time)")


LAUNCH_OFF_AIM_DEG = 5.0
"""deg; ``solve`` warns when the optimum's ball (its impact model) leaves farther than this from the
kick direction (the issue's 5 deg for a kick's launch): the G1's standing optimum, whose lean tilts
the swing plane, meets the ball 6.8 cm off its centre line and sends it 44.6 deg off."""


def _launch_off_aim(s: dict):
    """The optimum's launch azimuth less its kick direction (deg, wrapped), when larger than
    LAUNCH_OFF_AIM_DEG; else None."""
    azimuth, aim = s.get("launch_direction_deg"), s.get("kick_direction_deg") or 0.0
    if azimuth is None or not math.isfinite(azimuth) or not s.get("launch_velocity"):
        return None
    off = (azimuth - aim + 180.0) % 360.0 - 180.0
    return off if abs(off) > LAUNCH_OFF_AIM_DEG else None


def _kicking_leg(robot, spec, leg: str, quiet: bool = False):
    """The robot kicking with the leg ``--leg`` asks for: ``robot`` (the robot file's), ``other``
    (RobotModel.mirrored_kick) or ``auto`` (the other leg for a kick with the toe aimed to the
    kicking foot's outside, or a lateral kick to its inside: task.scenario.needs_other_leg), saying
    so on stderr when it switches; striking with the side edge for a lateral kick
    (task.scenario.striking_robot)."""
    from kickverify.errors import SpecError
    from kickverify.task.scenario import needs_other_leg, striking_robot

    if leg == "robot" or (leg == "auto" and not needs_other_leg(robot, spec)):
        return striking_robot(robot, spec)
    try:
        other = robot.mirrored_kick()
    except ValueError as exc:
        raise SpecError(f"{exc}; kick with the robot file's leg (--leg robot)") from None
    if leg == "auto" and not quiet:
        why = ("a lateral kick is struck with the outer edge of the foot on its side" if spec.lateral else
               f"a kick at {spec.kick_direction_deg:+g} deg is to the outside of {robot.kick.foot}, which would have "
               "to pass the support foot")
        print(f"kicking with {other.kick.foot} (--leg auto): {why}", file=sys.stderr)
    return striking_robot(other, spec)


def cmd_solve(args) -> int:
    from kickverify.io import check_writable_file
    from kickverify.robot import load_robot

    if args.out:
        check_writable_file(args.out)
    from kickverify.ocp.problem import MAX_KNOTS

    if not 10 <= args.knots <= MAX_KNOTS:
        from kickverify.errors import SpecError

        raise SpecError(f"--knots {args.knots}: give from 10 to {MAX_KNOTS} intervals")
    robot = load_robot(args.robot)
    from kickverify.spec import load_spec

    spec = load_spec(args.spec).with_overrides(kick_direction_deg=args.direction)
    robot = _kicking_leg(robot, spec, args.leg, quiet=args.json)
    progress = (lambda m: print(m, file=sys.stderr, flush=True)) if sys.stderr.isatty() and not args.json else None
    starts = tuple(x.strip() for x in args.starts.split(",") if x.strip())
    bad = [x for x in starts if x not in STARTS]
    if bad or not starts:
        from kickverify.errors import SpecError

        raise SpecError(f"--starts {args.starts!r}: give a comma-separated list of {', '.join(STARTS)}")
    summary, sol = solve_summary(robot, spec, args.objective, args.knots, progress, starts, solver=args.solver,
                                 compiled=True if args.compiled else None, mode=args.mode,
                                 envelope_margin=args.envelope_margin, plane=args.plane, max_cpu_s=args.max_cpu)
    if args.out:
        sol.trajectory.save(args.out)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print_solve(summary)
    return 0


def cmd_check(args) -> int:
    from kickverify.reports.check import junit_xml, run_check
    from kickverify.io import check_writable_file, write_atomic
    from kickverify.robot import load_robot
    from kickverify.spec import load_spec

    if args.junit:
        check_writable_file(args.junit)
    if not (args.min_ratio >= 0):
        from kickverify.errors import SpecError

        raise SpecError(f"--min-ratio {args.min_ratio}: give a number >= 0")
    robot = load_robot(args.robot)
    spec = load_spec(args.spec).with_overrides(kick_direction_deg=args.direction)
    robot = _kicking_leg(robot, spec, "auto", quiet=args.json)
    checks, summary = run_check(robot, spec, args.min_ratio, design=args.design, swing_law=args.swing_law or "auto")
    if args.junit:
        write_atomic(args.junit, junit_xml(checks, robot.name))
    if args.json:
        print(json.dumps(summary, indent=2))
    elif summary["passed"]:
        print(f"kickverify check: passed ({len(checks)} checks; ratio to the optimum {summary['ratio']:.3f} "
              f">= {args.min_ratio:g})")
    else:
        print(f"kickverify check: FAILED {len(summary['failed'])} of {len(checks)} checks")
        print(f"  {'check':34s} detail")
        for c in checks:
            if not c.passed:
                print(f"  {c.name:34s} {c.detail}")
    return 0 if summary["passed"] else 1


def cmd_report(args) -> int:
    from kickverify.reports import run_report

    if not 0 <= args.in_walk_trials <= 100:
        raise KickverifyError(f"--in-walk-trials {args.in_walk_trials}: give 0 (no in-walk section) to 100")
    starts = None
    if args.starts is not None:
        starts = tuple(x.strip() for x in args.starts.split(",") if x.strip())
        if not starts or any(x not in STARTS for x in starts):
            raise KickverifyError(f"--starts {args.starts!r}: give a comma-separated list of {', '.join(STARTS)}")
    run_report(robot=args.robot, spec=args.spec, out=args.out, progress=not args.quiet and sys.stderr.isatty(),
               in_walk_trials=args.in_walk_trials, standing_optimum=not args.no_standing_optimum,
               reuse=not args.no_reuse, starts=starts, direction=args.direction, swing_law=args.swing_law)
    return 0


def _sweep_progress():
    """A progress line on stderr (runs done, failures, ETA), rewritten in place; None when stderr
    is not a terminal."""
    if not sys.stderr.isatty():
        return None
    import time

    last = [0.0]

    def show(done, total, failed, eta):
        now = time.monotonic()
        if now - last[0] < 0.5 and done < total:
            return
        last[0] = now
        width = 30
        bar = "#" * int(width * done / max(total, 1))
        eta_text = "--" if eta != eta else f"{int(eta) // 60:d}:{int(eta) % 60:02d}"
        print(f"\r[{bar:<{width}s}] {done}/{total} runs, {failed} failed, ETA {eta_text}  ", end="" if done < total else "\n",
              file=sys.stderr, flush=True)
    return show


def cmd_sweep(args) -> int:
    from kickverify.study.sweep import run_sweep
    from kickverify.study.sweepfile import load_sweep

    sweep = load_sweep(args.sweep)
    summary = run_sweep(sweep, args.out, address=args.address, workers=args.workers, progress=_sweep_progress())
    n = summary["runs"]
    print(f"kickverify sweep {sweep.name}: {n['total']} runs ({n['ran_now']} run now, {n['recorded'] - n['ran_now']} "
          f"already in {args.out}), {n['failed']} failed; results in {args.out}/results.parquet, summary.json, figures/")
    for label, g in summary["groups"].items():
        d = g["distance"]
        if d:
            print(f"  {label:28s} distance {d['mean']:.3f} ± {d['sd']:.3f} m (min {d['min']:.3f}, max {d['max']:.3f}, "
                  f"n {d['n']})")
    return 0


def cmd_view(args) -> int:
    """MuJoCo's interactive viewer on a replay (kickverify.sim.view); one line and exit 2 without a display."""
    from kickverify.sim import view as viewer

    if not viewer.display_available():
        from kickverify.errors import OutputError

        raise OutputError(viewer.no_display_message(args.trajectory))
    from kickverify.robot import load_robot
    from kickverify.sim.replay import replay
    from kickverify.trajectory import KickTrajectory

    trajectory = KickTrajectory.load(args.trajectory)
    robot = load_robot(args.robot)
    result = replay(robot, trajectory, args.mode)
    print(f"viewer: {trajectory.source} kick on {robot.name}, {result.mode} replay; paused at the start "
          "(space: play/pause, arrows: step 10 ms, backspace: start; loops)")
    viewer.view(robot, result, args.trajectory)
    return 0


def cmd_replay(args) -> int:
    """Replay a saved KickTrajectory in MuJoCo with a ball and print the metrics."""
    import os

    if args.render:
        from kickverify.io import check_writable_file

        check_writable_file(args.render)
        if "mujoco" not in sys.modules:  # MUJOCO_GL must be set before mujoco is imported
            from kickverify.sim.render import prepare_environment

            prepare_environment()
    from kickverify.sim.replay import replay
    from kickverify.robot import load_robot
    from kickverify.trajectory import KickTrajectory

    trajectory = KickTrajectory.load(args.trajectory)
    robot = load_robot(args.robot)
    result = replay(robot, trajectory, args.mode, tracking_law=args.tracking_law)
    if args.render:
        from kickverify.sim.render import filmstrip

        filmstrip(robot, result, args.render)
    metrics = result.to_dict()
    if args.render:
        metrics["render"] = os.fspath(args.render)
    if args.json:
        print(json.dumps(metrics, indent=2))
        return 0
    f = lambda x, fmt: "n/a" if x is None else format(x, fmt)  # noqa: E731
    print(f"replay of {trajectory.source} kick on {robot.name}, mode {result.mode} "
          f"(timestep {result.timestep * 1e3:g} ms, control {result.control_rate:g} Hz)")
    for problem in result.problems:  # said first, loudly: the figures below are not a kick's
        print(f"  NOT A KICK: {problem}")
    print(f"  impact at {f(metrics['impact_time'], '.4f')} s, foot speed {f(metrics['impact_foot_speed'], '.3f')} m/s "
          f"(trajectory: {metrics['trajectory_impact_time']:.4f} s, {metrics['trajectory_impact_foot_speed']:.3f} m/s)")
    print(f"  ball launch {f(metrics['ball_launch_speed'], '.3f')} m/s, direction "
          f"{f(metrics['ball_launch_direction_deg'], '+.1f')} deg, elevation {f(metrics['ball_launch_elevation_deg'], '.1f')} deg")
    capped = f" (capped at the {metrics['field_length_m']:g} m field length)" if metrics["distance_capped"] else ""
    print(f"  kick distance {metrics['kick_distance_m']:.3f} m{capped}"
          f"{'' if metrics['ball_stopped'] else ', ball still moving at the time cap'}")
    print(f"  fell: {'yes' if metrics['fell'] else 'no'} (lowest trunk {metrics['min_trunk_height']:.3f} m, "
          f"largest tilt {metrics['max_trunk_tilt_deg']:.1f} deg), support foot slip {metrics['support_slip_m'] * 1e3:.1f} mm")
    print(f"  torque over envelope, peak {f(metrics['max_torque_over_envelope'], '.2f')} "
          f"(n/a: demanded beyond no-load speed); saturated {metrics['saturation_fraction'] * 100:.1f} % of the kick")
    print(f"  tracking RMS {metrics['tracking_rms_rad']:.4f} rad, peak {metrics['tracking_max_rad']:.4f} rad")
    for name, a in metrics["actuators"].items():
        if a["saturation_fraction"]:
            print(f"    {name:24s} over envelope {f(a['torque_over_envelope'], '.2f'):>7s}, "
                  f"saturated {a['saturation_fraction'] * 100:5.1f} %")
    if metrics["warnings"]:
        print(f"  MuJoCo warnings: {metrics['warnings']}")
    if args.render:
        print(f"  filmstrip written to {args.render}")
    return 0


def cmd_walk_kick(args) -> int:
    """The paper's experiment: N in-walk kicks from walking on the spot (Table I)."""
    from pathlib import Path

    from kickverify.io import check_writable_dir, write_atomic
    from kickverify.robot import load_robot
    from kickverify.spec import load_spec
    from kickverify.study.walkkick import walk_kick

    if args.out:
        check_writable_dir(args.out)
    robot = load_robot(args.robot)
    spec = load_spec(args.spec)
    progress = None
    if sys.stderr.isatty() and not args.json:
        def progress(message):
            print(f"\r{message} ...   ", end="", file=sys.stderr, flush=True)
    out = walk_kick(robot, spec, args.kick, args.trials, seed=args.seed, placement_error=args.placement_error,
                    objective=args.objective, progress=progress)
    if progress is not None:
        print(file=sys.stderr)
    text = json.dumps(out, indent=2)
    if args.out:
        Path(args.out).mkdir(parents=True, exist_ok=True)
        write_atomic(Path(args.out) / f"walk_kick_{args.kick}.json", text + "\n")
    if args.json:
        print(text)
        return 0
    s = out["summary"]
    f = lambda x, fmt: "n/a" if x is None else format(x, fmt)  # noqa: E731
    print(f"in-walk {out['label']} kick on {robot.name}: {s['trials']} trials from walking on the spot at "
          f"{s['nominal_frequency_hz']:g} steps/s; kick step {s['kick_duration_s']:.3f} s "
          f"(f_g = {s['kick_step_frequency_hz']:.3f} Hz)")
    print(f"  distance {f(s['mean_m'], '.3f')} ± {f(s['sd_m'], '.3f')} m (min {f(s['min_m'], '.3f')}, "
          f"max {f(s['max_m'], '.3f')}), falls {s['falls']}/{s['trials']}, launch speed {f(s['launch_speed_mean'], '.3f')} m/s")
    print(f"  ball placement error up to ±{out['setup']['placement_error_m'] * 100:g} cm (seed {out['setup']['seed']}); "
          f"turf rolling deceleration {out['setup']['turf_deceleration_m_s2']:g} m/s^2")
    for i, t in enumerate(out["trials"], 1):
        print(f"  trial {i:2d}: {f(t['kick_distance_m'], '6.3f')} m, launch {f(t['ball_launch_speed'], '.3f')} m/s at "
              f"{f(t['ball_launch_elevation_deg'], '.1f')} deg, fell {'yes' if t['fell'] else 'no'}, largest tilt "
              f"{f(t['max_trunk_tilt_deg'], '.1f')} deg")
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

    ana = sub.add_parser("analytic", help="the paper's kick (or the improved design) on a robot: phase table and trajectory")
    _add_spec_flags(ana)
    ana.add_argument("--design", choices=["paper", "improved"], default="paper",
                     help="paper: Ficht & Behnke's four phases (default); improved: envelope swing law, the leg's "
                          "own geometry, impact placed by the impact model")
    ana.add_argument("--impact", choices=["balanced", "ball-speed", "distance"], default=None,
                     help="improved design: what the impact placement maximises (default balanced: exit speed "
                          "along the kick times its closed-form distance)")
    ana.add_argument("--swing-law", choices=["auto", "line", "group"], default=None,
                     help="improved design: auto (default) swings a directed or lateral kick by the group law (every "
                          "actuator group on its own envelope law) where it is built and beats the line law, a kick "
                          "straight ahead by the line in the sagittal plane; line: one joint-space line always; group: "
                          "the group law straight ahead too (a 3-D kick, bounded by 'solve --plane 3d')")
    ana.add_argument("--direction", type=float, default=None, metavar="DEG",
                     help="kick direction, deg from straight ahead, positive to the left, -45 to 45 or +-90 (the lateral kick; spec "
                          "kick_direction_deg): the paper's circle turned about the vertical, or the improved "
                          "design's leg turned by its hip yaw and roll")
    ana.add_argument("--leg", default="auto", choices=["auto", "robot", "other"],
                     help="kicking leg of a directed kick: the robot file's (robot), its mirror (other), or auto: "
                          "the other leg for a kick aimed to the outside of the robot file's kicking foot")
    ana.add_argument("--out", default=None, help="write the KickTrajectory (.npz)")
    ana.add_argument("--json", action="store_true", help="machine-readable output")
    ana.set_defaults(func=cmd_analytic)

    sol = sub.add_parser("solve", help="solve the kick OCP and compare it with the analytic kick")
    _add_robot_spec(sol)
    sol.add_argument("--objective", default="foot-speed", choices=["foot-speed", "ball-speed", "distance", "min-time"],
                     help="what the optimum maximises (distance: the ball's travel, closed form of flight, bounces and roll)")
    sol.add_argument("--starts", default=",".join(STARTS),
                     help=f"comma-separated initial guesses, best kept (default {','.join(STARTS)})")
    sol.add_argument("--knots", type=int, default=100, help="collocation intervals (default 100)")
    sol.add_argument("--solver", default="ipopt", choices=["ipopt", "fatrop"],
                     help="NLP solver (default ipopt; fatrop: the structure-exploiting stage form, same optimum)")
    sol.add_argument("--compiled", action="store_true",
                     help="compile the whole NLP once and reuse it (compile cache, keyed by the exact problem; "
                          "README); without it the knot templates are compiled once per leg (KICKVERIFY_COMPILE=0: "
                          "nothing compiled)")
    sol.add_argument("--mode", default="fixed-trunk", choices=["fixed-trunk", "standing"],
                     help="fixed-trunk: the kicking leg with the trunk fixed (default); standing: the whole robot on its "
                          "support foot (floor wrench in friction and CoP limits, starts and ends balanced)")
    sol.add_argument("--envelope-margin", type=float, default=None,
                     help="fraction of each actuator's torque-speed envelope the plan may use (default 1: all of it, "
                          "the upper bound; e.g. 0.7 leaves head-room for a tracking controller; standing: the robot "
                          "file's [standing] envelope_margin when it sets one)")
    sol.add_argument("--direction", type=float, default=None, metavar="DEG",
                     help="kick direction, deg from straight ahead, positive to the left, -45 to 45 or +-90 (the lateral kick) "
                          "(spec kick_direction_deg; not 0: the 3-D kick)")
    sol.add_argument("--plane", default="auto", choices=["auto", "sagittal", "3d"],
                     help="joints the fixed-trunk kick moves: auto (sagittal unless the ball lies beyond the toe's "
                          "edge or the kick is aimed elsewhere), sagittal, or 3d (every leg joint, the ball sent along "
                          "the kick direction, the foot kept off the support foot)")
    sol.add_argument("--max-cpu", type=float, default=None, metavar="S",
                     help="IPOPT's CPU-time limit per problem, s (default 120 per 100 intervals: 240 for a refinement to 200)")
    sol.add_argument("--leg", default="auto", choices=["auto", "robot", "other"],
                     help="kicking leg: the robot file's (robot), its mirror (other), or auto: the other leg for a "
                          "kick aimed to the outside of the robot file's kicking foot")
    sol.add_argument("--out", default=None, help="write the optimal KickTrajectory (.npz)")
    sol.add_argument("--json", action="store_true", help="machine-readable output")
    sol.set_defaults(func=cmd_solve)

    chk = sub.add_parser("check", help="CI gate: the analytic kick is feasible and close enough to the optimum")
    _add_robot_spec(chk)
    chk.add_argument("--design", choices=["paper", "improved"], default="paper",
                     help="the analytic design to gate (default paper: foot speed against the foot-speed optimum; "
                          "improved: ball speed and distance against their optima)")
    chk.add_argument("--swing-law", choices=["auto", "line", "group"], default=None,
                     help="improved design: as analytic --swing-law; group straight ahead is held against the 3-D "
                          "optima (solve --plane 3d), which bound its 3-D kick")
    chk.add_argument("--min-ratio", type=float, default=0.9,
                     help="least analytic/optimal figure (default 0.9): impact foot speed (paper), ball exit "
                          "speed and distance (improved)")
    chk.add_argument("--direction", type=float, default=None, metavar="DEG",
                     help="kick direction, deg, -45 to 45 or +-90 (spec kick_direction_deg): the design aimed, against "
                          "the 3-D optimum (minutes of solving per objective); the leg as solve --leg auto")
    chk.add_argument("--junit", default=None, help="write a JUnit XML file, one test case per check")
    chk.add_argument("--json", action="store_true", help="machine-readable output")
    chk.set_defaults(func=cmd_check)

    rep = sub.add_parser("report", help="run the whole chain and write the comparison report")
    _add_robot_spec(rep)
    rep.add_argument("--out", default="report", help="output directory (default ./report)")
    rep.add_argument("--quiet", action="store_true", help="no progress (shown when stderr is a terminal)")
    rep.add_argument("--in-walk-trials", type=int, default=10,
                     help="in-walk kicks per kick kind in the in-walk section (the paper's 10; 0: no section)")
    rep.add_argument("--no-standing-optimum", action="store_true",
                     help="leave out the whole-body optimum standing on one foot (minutes to solve on a large robot)")
    rep.add_argument("--starts", default=None,
                     help=f"comma-separated initial guesses of the fixed-trunk optima (default {','.join(STARTS)})")
    rep.add_argument("--no-reuse", action="store_true",
                     help="solve every optimum again instead of using one an identical earlier solve stored")
    rep.add_argument("--direction", type=float, default=None, metavar="DEG",
                     help="kick direction, deg, -45 to 45 or +-90 (spec kick_direction_deg): both designs aimed and the 3-D "
                          "foot-speed optimum (minutes to solve), no in-walk section; the leg as solve --leg auto")
    rep.add_argument("--swing-law", choices=["auto", "line", "group"], default="auto",
                     help="the improved design's, as analytic --swing-law; group straight ahead: a 3-D kick against "
                          "the 3-D optima, no standing optimum")
    rep.set_defaults(func=cmd_report)

    rpl = sub.add_parser("replay", help="replay a trajectory in MuJoCo with a ball and print the metrics")
    rpl.add_argument("trajectory", help="KickTrajectory file (.npz) from 'kickverify analytic --out'")
    rpl.add_argument("--robot", default="op2x", help="built-in name or robot TOML (default op2x)")
    rpl.add_argument("--mode", choices=["fixed-trunk", "standing"], default="fixed-trunk",
                     help="fixed-trunk: trunk held at the stance height; standing: free robot with balance control")
    rpl.add_argument("--tracking-law", choices=["scale", "qp"], default=None,
                     help="standing replay of a whole-body (standing) optimum: how the tracker fits its feedback to "
                          "the contact (default: the robot file's [standing] tracking_law, else scale)")
    rpl.add_argument("--render", default=None, metavar="FILE.png", help="write a filmstrip of the kick (needs libOSMesa)")
    rpl.add_argument("--json", action="store_true", help="machine-readable output")
    rpl.set_defaults(func=cmd_replay)

    wk = sub.add_parser("walk-kick", help="the paper's experiment: in-walk kicks from walking on the spot (Table I)")
    _add_robot_spec(wk)
    wk.add_argument("--kick", choices=["analytic", "improved", "optimal", "waveform"], default="analytic",
                    help="analytic: the paper's kick (default); improved: the improved design; optimal: an OCP optimum "
                         "(--objective); waveform: the baseline, a reconstruction of the 2023 NimbRo in-walk kick")
    wk.add_argument("--trials", type=int, default=10, help="number of in-walk kicks, each a fresh simulation (default 10)")
    wk.add_argument("--seed", type=int, default=0, help="seed of the ball placement errors (default 0)")
    wk.add_argument("--placement-error", type=float, default=0.01,
                    help="m, largest ball placement error in x and in y (uniform; default 0.01)")
    wk.add_argument("--objective", choices=["foot-speed", "ball-speed", "distance"], default="distance",
                    help="the OCP objective of --kick optimal (default distance)")
    wk.add_argument("--json", action="store_true", help="print one JSON object")
    wk.add_argument("--out", default=None, help="also write DIR/walk_kick_KICK.json")
    wk.set_defaults(func=cmd_walk_kick)

    vw = sub.add_parser("view", help="MuJoCo's interactive viewer on a replay (needs a display)")
    vw.add_argument("trajectory", help="KickTrajectory file (.npz)")
    vw.add_argument("--robot", default="op2x", help="built-in name or robot TOML (default op2x)")
    vw.add_argument("--mode", choices=["fixed-trunk", "standing"], default="fixed-trunk",
                    help="replay mode (as for replay)")
    vw.set_defaults(func=cmd_view)

    swp = sub.add_parser("sweep", help="run a sweep file's grid and random runs on Ray, resumable")
    swp.add_argument("sweep", help="sweep TOML file (README, Sweeps)")
    swp.add_argument("--out", required=True, help="output directory (results.parquet, summary.json, figures/); "
                                                  "rerunning into it resumes")
    swp.add_argument("--address", default=None,
                     help="join this Ray cluster (host:port; keep it on a private network or an SSH tunnel) "
                          "instead of starting a local instance on 127.0.0.1")
    swp.add_argument("--workers", type=int, default=None, help="worker processes of the local instance (default: one per core)")
    swp.set_defaults(func=cmd_sweep)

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
    except BrokenPipeError:  # output piped into e.g. `head`
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
