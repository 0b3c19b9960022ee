"""Pinocchio → CasADi bridge: rigid-body dynamics of any Pinocchio model as ``casadi.Function``.

The PyPI ``pin`` wheel has no ``pinocchio.casadi``. The compiled module ``kickverify.ocp._bridge``
(sources in ``kickverify/ocp/bridge/``) runs Pinocchio's own templated algorithms with
``casadi::SX`` as the scalar, exactly as ``pinocchio.casadi`` does. The model crosses to C++ as
Pinocchio's text serialisation (``Model.saveToString()``); each function comes back as a
serialised ``casadi.Function`` string.

Usage::

    dyn = CasadiDynamics(pin_model)
    a = dyn.aba()(q, v, tau)                               # forward dynamics
    p, R = dyn.frame_placement("left_foot")(q)
    J = dyn.frame_jacobian("left_foot", "LOCAL_WORLD_ALIGNED")(q)

Every method returns a ``casadi.Function`` with named inputs and outputs, built once per
``CasadiDynamics`` instance and then cached; call it with numbers (DM/numpy) or with symbols
(SX/MX) inside an optimal-control problem. Conventions are Pinocchio's: ``q`` has ``model.nq``
entries (a free-flyer root holds position and the quaternion ``x, y, z, w``), ``v``, ``a`` and
``tau`` have ``model.nv``; spatial quantities are (linear, angular). ``model.armature`` is part of
``rnea``, ``crba`` and ``aba`` (Pinocchio 4 adds it to the joint-space inertia).
"""

from __future__ import annotations

from typing import Any

import casadi
import pinocchio

from kickverify.errors import BridgeError, RobotFileError

__all__ = ["CasadiDynamics", "REFERENCE_FRAMES", "load_extension"]

#: Names accepted for the ``reference`` argument, with Pinocchio's enumeration values.
REFERENCE_FRAMES = {
    "LOCAL": pinocchio.ReferenceFrame.LOCAL,
    "WORLD": pinocchio.ReferenceFrame.WORLD,
    "LOCAL_WORLD_ALIGNED": pinocchio.ReferenceFrame.LOCAL_WORLD_ALIGNED,
}

_FIX = "rebuild it with `make test`, or `pip install -e .` in the checkout"
_extension: Any = None


def load_extension() -> Any:
    """Import the compiled bridge and check it matches the running ``pin`` and ``casadi``.

    Raises :class:`~kickverify.errors.BridgeError` (one line: the problem and the fix) when the
    module is missing, does not load, or was compiled against other versions.
    """
    global _extension
    if _extension is not None:
        return _extension
    # pinocchio and casadi are imported above: libpinocchio_default, libboost_serialization and
    # libcasadi are then already loaded, and the extension's dependencies resolve to those very
    # files whatever its rpath says.
    try:
        from kickverify.ocp import _bridge  # type: ignore[attr-defined]
    except ImportError as exc:
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise BridgeError(
            f"the compiled Pinocchio->CasADi bridge kickverify.ocp._bridge is missing or does not "
            f"load ({detail}); {_FIX}"
        ) from exc
    built = (_bridge.PINOCCHIO_VERSION, _bridge.CASADI_VERSION)
    running = (pinocchio.__version__, casadi.__version__)
    if built != running:
        raise BridgeError(
            f"the Pinocchio->CasADi bridge was compiled against pin {built[0]} and casadi "
            f"{built[1]} but pin {running[0]} and casadi {running[1]} are installed; {_FIX}"
        )
    _extension = _bridge
    return _bridge


def _reference_code(reference: Any) -> int:
    """``reference`` as Pinocchio's ReferenceFrame code; accepts the enum or its name."""
    if isinstance(reference, pinocchio.ReferenceFrame):
        return int(reference)
    if isinstance(reference, str) and reference.upper() in REFERENCE_FRAMES:
        return int(REFERENCE_FRAMES[reference.upper()])
    raise ValueError(
        f"reference frame {reference!r} is not one of {', '.join(REFERENCE_FRAMES)} "
        "(or a pinocchio.ReferenceFrame)"
    )


class CasadiDynamics:
    """CasADi functions of one Pinocchio model's dynamics and kinematics.

    Args:
        model: any ``pinocchio.Model`` (free-flyer or fixed base, with or without armature).
            The model is copied at construction; later changes to it are not seen.

    Raises:
        BridgeError: the compiled bridge is missing or was built for other pin/casadi versions.
    """

    def __init__(self, model: pinocchio.Model) -> None:
        extension = load_extension()
        self.model = model
        self._impl = extension.Model(model.saveToString())
        if (self._impl.nq, self._impl.nv) != (model.nq, model.nv):  # pragma: no cover - a bug
            raise BridgeError(
                f"the bridge read model {model.name!r} with nq={self._impl.nq}, nv={self._impl.nv} "
                f"instead of nq={model.nq}, nv={model.nv}; {_FIX}"
            )
        self._cache: dict[tuple, casadi.Function] = {}

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    # -- plumbing ------------------------------------------------------------------------------
    def _function(self, key: tuple, build) -> casadi.Function:
        function = self._cache.get(key)
        if function is None:
            function = casadi.Function.deserialize(build())
            self._cache[key] = function
        return function

    def frame_id(self, name: str) -> int:
        """Index of the frame called ``name`` (first match, as ``Model.getFrameId``)."""
        if not self.model.existFrame(name):
            known = ", ".join(frame.name for frame in self.model.frames)
            raise RobotFileError(
                f"frame {name!r} is not in the Pinocchio model {self.model.name!r}; "
                f"its frames are: {known}"
            )
        return int(self.model.getFrameId(name))

    # -- joint-space dynamics --------------------------------------------------------------------
    def aba(self) -> casadi.Function:
        """Forward dynamics ``aba(q[nq], v[nv], tau[nv]) -> a[nv]`` (articulated-body algorithm)."""
        return self._function(("aba",), self._impl.aba)

    def rnea(self) -> casadi.Function:
        """Inverse dynamics ``rnea(q, v, a) -> tau`` (recursive Newton-Euler), armature included."""
        return self._function(("rnea",), self._impl.rnea)

    def crba(self) -> casadi.Function:
        """Joint-space inertia ``crba(q) -> M[nv x nv]``, full symmetric, armature on the diagonal."""
        return self._function(("crba",), self._impl.crba)

    def bias(self) -> casadi.Function:
        """Nonlinear effects ``bias(q, v) -> b`` = Coriolis, centrifugal and gravity torques."""
        return self._function(("bias",), self._impl.bias)

    def gravity(self) -> casadi.Function:
        """Generalised gravity ``gravity(q) -> g``."""
        return self._function(("gravity",), self._impl.gravity)

    # -- frames --------------------------------------------------------------------------------
    def frame_placement(self, name: str) -> casadi.Function:
        """World placement of frame ``name``: ``(q) -> (p[3], R[3x3])``."""
        fid = self.frame_id(name)
        return self._function(("frame_placement", fid), lambda: self._impl.frame_placement(fid))

    def frame_velocity(self, name: str, reference: Any = "LOCAL") -> casadi.Function:
        """Spatial velocity of frame ``name``: ``(q, v) -> (linear[3], angular[3])``.

        ``reference``: ``"LOCAL"``, ``"WORLD"`` or ``"LOCAL_WORLD_ALIGNED"`` (or the enum), as in
        ``pinocchio.getFrameVelocity``.
        """
        fid, ref = self.frame_id(name), _reference_code(reference)
        return self._function(
            ("frame_velocity", fid, ref), lambda: self._impl.frame_velocity(fid, ref)
        )

    def frame_acceleration(
        self, name: str, reference: Any = "LOCAL", classical: bool = False
    ) -> casadi.Function:
        """Acceleration of frame ``name``: ``(q, v, a) -> (linear[3], angular[3])``.

        The spatial acceleration of ``pinocchio.getFrameAcceleration``; with ``classical=True``
        the classical one (``getFrameClassicalAcceleration``: the linear part is the second time
        derivative of the frame origin, what a contact constraint wants).
        """
        fid, ref = self.frame_id(name), _reference_code(reference)
        classical = bool(classical)
        return self._function(
            ("frame_acceleration", fid, ref, classical),
            lambda: self._impl.frame_acceleration(fid, ref, classical),
        )

    def frame_jacobian(self, name: str, reference: Any = "LOCAL") -> casadi.Function:
        """Frame Jacobian ``(q) -> J[6 x nv]`` (rows: linear, angular), as ``computeFrameJacobian``."""
        fid, ref = self.frame_id(name), _reference_code(reference)
        return self._function(
            ("frame_jacobian", fid, ref), lambda: self._impl.frame_jacobian(fid, ref)
        )

    # -- centre of mass and centroidal ---------------------------------------------------------
    def com(self) -> casadi.Function:
        """Centre of mass of the whole model in the world frame: ``(q) -> com[3]``."""
        return self._function(("com",), self._impl.com)

    def com_jacobian(self) -> casadi.Function:
        """Jacobian of the centre of mass: ``(q) -> J[3 x nv]``."""
        return self._function(("com_jacobian",), self._impl.com_jacobian)

    def centroidal_momentum(self) -> casadi.Function:
        """Centroidal momentum ``(q, v) -> (linear[3], angular[3])``.

        Linear momentum and angular momentum about the centre of mass, in world axes
        (``pinocchio.computeCentroidalMomentum``'s ``data.hg``).
        """
        return self._function(("centroidal_momentum",), self._impl.centroidal_momentum)

    def centroidal_map(self) -> casadi.Function:
        """Centroidal momentum matrix ``(q) -> Ag[6 x nv]`` with ``h = Ag v`` (``ccrba``)."""
        return self._function(("centroidal_map",), self._impl.centroidal_map)
