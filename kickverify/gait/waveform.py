"""The waveform in-walk kick: a RECONSTRUCTION of the paper's baseline, not the team's code.

The 2023 NimbRo paper (Pavlichenko et al., RoboCup 2023, ref. [4] of the kick paper) describes its
in-walk kick only as a parametric kick "formed by waveforms added to the gait's leg
trajectories"; the team's public code (AIS-Bonn/humanoid_op_ros, 2018) has no in-walk kick. This
module builds one faithful in spirit and labels it as a reconstruction everywhere:

- the kick step keeps the nominal gait frequency (the step is not stretched, unlike eq. (9)),
  and its double-support windows are the gait's own;
- over the kicking foot's time in the air, u ∈ [0, 1] (swing phase), the gait's swing foot gets a
  sagittal offset made of a back-swing lobe and a forward lobe, and a lift lobe:

      x_o(u) = −A_back·L(u; 0, u_back) + A_fwd·L(u; u_fwd0, 1),      z_o(u) = A_lift·L(u; 0, u_lift)

  with the smooth lobe L(u; a, b) = sin²(π (u − a)/(b − a)) on [a, b] and 0 outside (a sine
  segment with zero-slope fillets at both ends, so offsets and their rates are continuous and
  the foot lands where the gait puts it);
- no feedforward of its own: the gait's joint PD and quasi-static torques track it, under the same
  torque–speed envelopes as every other kick.

Default amplitudes and windows were tuned for distance on the OP2X with the default spec without
falling, with ``bench/bench_walk.py --tune-waveform`` (the search and its result are in
bench/README.md).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from kickverify.errors import SpecError

LABEL = "waveform (reconstruction of the 2023 NimbRo in-walk kick)"


@dataclass(frozen=True)
class WaveformParams:
    back: float = 0.12        #: m, A_back: back-swing amplitude
    forward: float = 0.24     #: m, A_fwd: forward amplitude
    lift: float = 0.04        #: m, A_lift
    back_end: float = 0.35    #: u_back: the back-swing lobe spans [0, u_back] of the swing
    forward_start: float = 0.20  #: u_fwd0: the forward lobe spans [u_fwd0, 1]
    lift_end: float = 1.0     #: u_lift: the lift lobe spans [0, u_lift]

    def check(self) -> "WaveformParams":
        for name in ("back", "forward", "lift"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 <= v <= 0.5):
                raise SpecError(f"waveform {name} = {v!r} m is outside [0, 0.5]")
        for name in ("back_end", "forward_start", "lift_end"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 <= v <= 1.0):
                raise SpecError(f"waveform {name} = {v!r} is outside [0, 1] (a fraction of the swing)")
        if self.back_end <= 0 or self.forward_start >= 1 or self.lift_end <= 0:
            raise SpecError("waveform lobes need back_end > 0, forward_start < 1 and lift_end > 0")
        return self

    def as_dict(self) -> dict:
        return asdict(self)


def lobe(u, a: float, b: float):
    """L(u; a, b) = sin²(π (u − a)/(b − a)) on [a, b], 0 outside."""
    u = np.asarray(u, float)
    s = np.clip((u - a) / (b - a), 0.0, 1.0)
    return np.sin(np.pi * s) ** 2


def offsets(params: WaveformParams, u) -> np.ndarray:
    """(n, 3) sagittal foot offsets (x, 0, z) at swing phases u."""
    u = np.atleast_1d(np.asarray(u, float))
    p = params
    x = -p.back * lobe(u, 0.0, p.back_end) + p.forward * lobe(u, p.forward_start, 1.0)
    z = p.lift * lobe(u, 0.0, p.lift_end)
    return np.stack([x, np.zeros_like(x), z], axis=1)
