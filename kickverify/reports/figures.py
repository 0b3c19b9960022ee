"""The report's figures (matplotlib, Agg backend: no display needed).

Each function takes plain data (KickTrajectory, Audit, ReplayResult, RobotModel) and writes one
PNG; none of them computes a figure of merit.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np

from kickverify.task.actuator import envelope_bounds  # noqa: E402

PHASE_COLOURS = {"prepare": "#dbe9f6", "swing": "#fde2c8", "continue": "#e2f3d9", "return": "#eadcf2"}
KICK_STYLES = {"analytic": dict(color="#1f77b4", ls="-"), "foot-speed": dict(color="#d62728", ls="--"),
               "ball-speed": dict(color="#2ca02c", ls=":"), "distance": dict(color="#9467bd", ls="-."),
               "improved": dict(color="#ff7f0e", ls="-"), "standing": dict(color="#8c564b", ls="-")}
DPI = 110


def _shade_phases(ax, trajectory):
    b = trajectory.phase_boundaries
    for i, label in enumerate(trajectory.phase_labels):
        if b[i + 1] > b[i]:
            ax.axvspan(b[i], b[i + 1], color=PHASE_COLOURS.get(label, "#eeeeee"), alpha=0.8, lw=0)
            ax.text(0.5 * (b[i] + b[i + 1]), 1.0, label[0].upper(), transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=9)


def swing_joint(robot):
    """(leg model, the swing joint's index, its sign, a label): the hip pitch (forward positive), or
    for the lateral kick (the side edge striking) the hip roll, outward positive
    (analytic.joint.lateral_leg)."""
    leg = robot.leg_model()
    if getattr(robot, "strikes_with_side", False):
        from kickverify.analytic.joint import lateral_leg

        leg = lateral_leg(robot, leg)
        return leg, leg.index(leg.hip_pitch), leg.hip_forward_sign, "hip roll outward from stance"
    return leg, leg.index(leg.hip_pitch), leg.hip_forward_sign, "hip pitch from stance"


def joint_trajectories(path, robot, kicks: dict):
    """Hip (swing angle, :func:`swing_joint`) and knee of every kick over time, analytic phases
    shaded (paper Fig. 3)."""
    leg, i_hip, sign, what = swing_joint(robot)
    i_knee = leg.index(leg.knee) if leg.knee else None
    rows = 2 if i_knee is not None else 1
    fig, axes = plt.subplots(rows, 1, figsize=(7.5, 2.6 * rows + 0.4), sharex=True, squeeze=False)
    axes = axes[:, 0]
    analytic = kicks.get("analytic")
    for ax in axes:
        if analytic is not None:
            _shade_phases(ax, analytic)
    for name, tr in kicks.items():
        style = KICK_STYLES.get(name, {})
        swing = (tr.q[:, i_hip] - leg.q_stance[i_hip]) * sign
        axes[0].plot(tr.t, swing, label=name, **style)
        axes[0].axvline(tr.impact_time, color=style.get("color", "k"), lw=0.8, alpha=0.6)
        if i_knee is not None:
            axes[1].plot(tr.t, tr.q[:, i_knee], label=name, **style)
    axes[0].set_ylabel(f"swing angle θ_l (rad)\n({what})")
    if i_knee is not None:
        axes[1].set_ylabel(f"{leg.knee} (rad)")
    axes[-1].set_xlabel("time (s)")
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle("Kicking-leg trajectories (phases of the analytic kick shaded; vertical lines: impact)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def torque_speed(path, robot, audits: dict):
    """Each kicking-leg actuator's torque against its speed, with the envelope, for every kick."""
    leg = robot.leg_model()
    acts = [a for a in leg.actuators]
    used = [k for k, a in enumerate(acts) if any(np.abs(au.actuators[k].torque).max() > 1e-6 for au in audits.values())]
    used = used or list(range(len(acts)))
    cols = min(3, len(used))
    rows = math.ceil(len(used) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.0 * rows), squeeze=False)
    for n, k in enumerate(used):
        ax = axes[n // cols][n % cols]
        a = acts[k]
        w = np.linspace(-1.2 * a.no_load_speed, 1.2 * a.no_load_speed, 400)
        lo, hi = envelope_bounds(a.stall_torque, a.no_load_speed, w)
        ax.fill_between(w, lo, hi, color="#eeeeee", label="envelope")
        ax.plot(w, hi, color="k", lw=0.8)
        ax.plot(w, lo, color="k", lw=0.8)
        for name, au in audits.items():
            style = KICK_STYLES.get(name, {})
            ax.plot(au.actuators[k].speed, au.actuators[k].torque, lw=1.0, label=name, **style)
        ax.set_title(f"{a.name} ({a.motors} motors)", fontsize=9)
        ax.set_xlabel("speed (rad/s)", fontsize=8)
        ax.set_ylabel("torque (N m)", fontsize=8)
        ax.tick_params(labelsize=7)
    for n in range(len(used), rows * cols):
        axes[n // cols][n % cols].axis("off")
    axes[0][0].legend(fontsize=7, loc="best")
    fig.suptitle("Actuator torque against speed, inside the torque–speed envelope (back-EMF)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def foot_speed(path, robot, kicks: dict):
    """Speed of the toe's contact point along the kick direction over time, impact marked."""
    import pinocchio as pin

    leg = robot.leg_model()
    model, data = leg.pin_model, leg.pin_model.createData()
    C = leg.coupling
    fig, ax = plt.subplots(figsize=(7.5, 3.2))
    for name, tr in kicks.items():
        style = KICK_STYLES.get(name, {})
        speed = np.empty(len(tr.t))
        for i in range(len(tr.t)):
            J = pin.computeFrameJacobian(model, data, C @ tr.q[i], leg.contact_id, pin.LOCAL_WORLD_ALIGNED)
            speed[i] = (J[:3] @ (C @ tr.v[i]))[0]
        ax.plot(tr.t, speed, label=name, **style)
        ax.plot([tr.impact_time], [tr.impact_foot_speed], "o", color=style.get("color", "k"))
        ax.annotate(f"{tr.impact_foot_speed:.2f} m/s", (tr.impact_time, tr.impact_foot_speed), fontsize=8,
                    xytext=(5, 5), textcoords="offset points")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("foot speed along the kick (m/s)")
    ax.legend(fontsize=8)
    ax.set_title("Contact-point speed (dots: impact)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def ball_paths(path, replays: dict):
    """The ball's path seen from above for every replay, with the distances."""
    fig, ax = plt.subplots(figsize=(7.5, 3.6))
    for (kick, mode), r in replays.items():
        style = dict(KICK_STYLES.get(kick, {}))
        if mode == "standing":
            style["ls"] = "-."
        xy = r.ball_xy
        ok = np.all(np.isfinite(xy), axis=1)
        ax.plot(xy[ok, 0], xy[ok, 1], lw=1.2, label=f"{kick}, {mode}: {r.kick_distance_m:.2f} m"
                + (" (capped)" if r.distance_capped else ""), **style)
        ax.plot(r.ball_rest_position[0], r.ball_rest_position[1], "x", color=style.get("color", "k"))
    ax.set_xlabel("x (m), kick direction")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7, loc="best")
    ax.set_title("Ball paths from above (x: where it came to rest)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


# ------------------------------------------------------------------------------------ seeing a kick
def replay_pictures(directory, robot, replays: dict, say=lambda message: None, animate: bool = True) -> list[dict]:
    """For every replay ((kick, mode) -> ReplayResult): a filmstrip PNG (side and front-side
    views around the impact, :func:`kickverify.sim.render.filmstrip`) and an animated WebP (real
    time, then the impact at 1/10 speed, :func:`kickverify.sim.animate.animation`) in
    ``directory``. One :class:`~kickverify.sim.render.Studio` for all (a scene and renderer per
    replay mode). Returns [{"kick", "mode", "filmstrip", "animation", "frames"}] (file names)."""
    from kickverify.sim import animate as anim
    from kickverify.sim import render

    out = []
    with render.Studio() as studio:
        for (kick, mode), result in replays.items():
            strip = f"5_filmstrip_{kick}_{mode}.png"
            say(f"rendering {strip}")
            render.filmstrip(robot, result, directory / strip, studio=studio)
            item = {"kick": kick, "mode": mode, "filmstrip": strip, "animation": None, "frames": 0}
            if animate:
                name = f"6_animation_{kick}_{mode}.webp"
                say(f"rendering {name}")
                item["frames"] = anim.animation(robot, result, directory / name, studio=studio)["frames"]
                item["animation"] = name
            out.append(item)
    return out


# ------------------------------------------------------------------------- standing on one leg
SMOOTH_TICKS = 10  #: control ticks (1 kHz) of the running mean drawn for a replayed CoP (contact forces chatter)


def _smooth(x, n):
    """Running mean over ``n`` rows, nan rows left out."""
    if len(x) < n:
        return x
    ok = np.isfinite(x).all(axis=1)
    xs = np.where(ok[:, None], x, 0.0)
    kernel = np.ones(n)
    num = np.column_stack([np.convolve(xs[:, j], kernel, "same") for j in range(x.shape[1])])
    den = np.convolve(ok.astype(float), kernel, "same")[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / den, np.nan)


def cop_paths(path, sole_half, sole_centre, cop_margin, kicks: dict):
    """The support foot's centre of pressure inside its sole (top view, m from the sole frame):
    for each kick name -> (KickTrajectory with a planned ``contact_wrench`` or None, ReplayResult
    of its standing replay or None), the planned path (from the plan's floor wrench) and the
    measured one (the replay's ``support_cop``, over the trajectory's time), the impact marked."""
    (hx, hy), (cx, cy) = sole_half, sole_centre
    mx, my = np.broadcast_to(np.asarray(cop_margin, float), (2,))  # the plan's margin along x and y (ocp.standing.cop_margin)
    fig, ax = plt.subplots(figsize=(5.2, 6.4))
    ax.add_patch(plt.Rectangle((cy - hy, cx - hx), 2 * hy, 2 * hx, fill=False, lw=1.5, color="k", label="sole"))
    inside = f"{mx * 1000:.0f} mm" if abs(mx - my) < 1e-9 else f"{mx * 1000:.0f} / {my * 1000:.1f} mm"
    ax.add_patch(plt.Rectangle((cy - hy + my, cx - hx + mx), 2 * (hy - my), 2 * (hx - mx), fill=False, lw=0.8,
                               ls="--", color="0.4", label=f"planned limit ({inside} inside)"))
    for name, (tr, rep) in kicks.items():
        style = KICK_STYLES.get(name, dict(color="#444444"))
        colour = style.get("color", "#444444")
        if tr is not None and tr.contact_wrench is not None:
            w = tr.contact_wrench
            x, y = -w[:, 4] / w[:, 2], w[:, 3] / w[:, 2]
            ax.plot(y, x, color=colour, lw=1.6, label=f"{name}: planned")
            k = int(np.argmin(np.abs(tr.t - tr.impact_time)))
            ax.plot(y[k], x[k], "o", color=colour, ms=6)
        if rep is not None and len(rep.support_cop):
            t = rep.t[:len(rep.support_cop)]
            t0, t1 = (tr.t[0], tr.t[-1]) if tr is not None else (t[0], t[-1])
            keep = (t >= t0) & (t <= t1)
            cop = _smooth(rep.support_cop[keep], SMOOTH_TICKS)
            ax.plot(cop[:, 1], cop[:, 0], color=colour, lw=0.8, alpha=0.7,
                    label=f"{name}: replayed ({SMOOTH_TICKS} ms mean)")
            if np.isfinite(rep.impact_time):
                k = int(np.argmin(np.abs(t[keep] - rep.impact_time)))
                ax.plot(cop[k, 1], cop[k, 0], "x", color=colour, ms=7)
    ax.set_aspect("equal")
    ax.set_xlim(cy - 1.3 * hy, cy + 1.3 * hy)
    ax.set_ylim(cx - 1.15 * hx, cx + 1.15 * hx)
    ax.invert_xaxis()  # left of the robot on the left, seen from above with x up
    ax.set_xlabel("y (m, left +)")
    ax.set_ylabel("x (m, forward +)")
    ax.legend(loc="lower center", fontsize=7, bbox_to_anchor=(0.5, 1.0), ncol=2)
    ax.set_title("Support foot: centre of pressure (o planned impact, x replayed)", fontsize=9, pad=42)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
