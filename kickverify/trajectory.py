"""KickTrajectory: the one contract between the parts (DESIGN.md, "Data flow").

Joint motion in the robot's independent coordinates (the kicking leg's, or for a whole-body kick
both legs'), sampled on a time grid, with phase labels, the impact time and the parameters that
made it. The rest of the robot holds its stance. A whole-body trajectory adds the trunk's pose
(``base``: x, y, z, yaw, pitch, roll, with R = R_z R_y R_x) and the planned wrench of the support
sole (``contact_wrench``: force and torque in the sole frame). Saved as a NumPy ``.npz`` with a
JSON metadata entry.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kickverify.errors import TrajectoryFileError

FORMAT_VERSION = 1


@dataclass
class KickTrajectory:
    t: np.ndarray                 #: (N,) s
    joint_names: list[str]        #: the kicking leg's independent coordinates
    q: np.ndarray                 #: (N, n) rad
    v: np.ndarray                 #: (N, n) rad/s
    a: np.ndarray                 #: (N, n) rad/s²
    tau: np.ndarray               #: (N, n) N m, inverse dynamics with the trunk fixed
    phase: np.ndarray             #: (N,) phase label index into `phase_labels`
    phase_labels: list[str]
    phase_boundaries: list[float]  #: start of each phase and the end of the last, s
    impact_time: float            #: s
    impact_foot_speed: float      #: m/s, contact point speed along the kick direction at impact
    source: str                   #: "analytic" or "ocp"
    robot: str
    parameters: dict = field(default_factory=dict)
    base: np.ndarray | None = None            #: (N, 6) m, rad: whole-body kicks only
    contact_wrench: np.ndarray | None = None  #: (N, 6) N, N m: whole-body kicks only

    def __post_init__(self):
        n = len(self.t)
        for name in ("q", "v", "a", "tau"):
            arr = np.asarray(getattr(self, name), float)
            if arr.shape != (n, len(self.joint_names)):
                raise ValueError(f"KickTrajectory.{name} has shape {arr.shape}, expected {(n, len(self.joint_names))}")
            setattr(self, name, arr)
        for name in ("base", "contact_wrench"):
            arr = getattr(self, name)
            if arr is not None:
                arr = np.asarray(arr, float)
                if arr.shape != (n, 6):
                    raise ValueError(f"KickTrajectory.{name} has shape {arr.shape}, expected {(n, 6)}")
                setattr(self, name, arr)
        self.t = np.asarray(self.t, float)
        self.phase = np.asarray(self.phase, int)

    @property
    def whole_body(self) -> bool:
        return self.base is not None

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def save(self, path: str | Path) -> None:
        from kickverify.io import write_atomic

        meta = dict(format_version=FORMAT_VERSION, joint_names=self.joint_names, phase_labels=self.phase_labels,
                    phase_boundaries=self.phase_boundaries, impact_time=self.impact_time,
                    impact_foot_speed=self.impact_foot_speed, source=self.source, robot=self.robot,
                    parameters=self.parameters)
        buf = io.BytesIO()
        extra = {k: getattr(self, k) for k in ("base", "contact_wrench") if getattr(self, k) is not None}
        np.savez_compressed(buf, t=self.t, q=self.q, v=self.v, a=self.a, tau=self.tau, phase=self.phase,
                            meta=np.array(json.dumps(meta, sort_keys=True)), **extra)
        write_atomic(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | Path) -> "KickTrajectory":
        path = Path(path)
        if not path.is_file():
            raise TrajectoryFileError(f"trajectory file {path} not found")
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                arrays = {k: z[k] for k in ("t", "q", "v", "a", "tau", "phase")}
                arrays.update({k: z[k] for k in ("base", "contact_wrench") if k in z.files})
        except Exception as exc:  # not an npz, truncated, missing keys
            raise TrajectoryFileError(f"{path}: not a kickverify trajectory ({type(exc).__name__}); "
                                      "write one with 'kickverify analytic --out' or 'kickverify solve --out'") from None
        if meta.get("format_version") != FORMAT_VERSION:
            raise TrajectoryFileError(f"{path}: trajectory format {meta.get('format_version')} is not {FORMAT_VERSION}")
        meta.pop("format_version")
        return cls(**arrays, **meta)
