"""Sweep files: plain TOML data naming a robot, a base spec and what varies.

```toml
[sweep]
robot = "op2x"                 # built-in name or robot TOML (a relative path is relative to this file)
spec = "../op2x_feasible.toml" # optional base spec file ([kick] table), relative to this file
kicks = ["analytic", "distance"]   # from study.KICK_KINDS (default: analytic)
modes = ["fixed-trunk"]        # replay modes (default: fixed-trunk)
samples = 20                   # random draws per grid point (default 1; needs [random] when > 1)
seed = 7                       # integer; required when [random] has an entry

[base]                         # optional: KickSpec fields over the base spec
theta_ext = 0.1

[grid]                         # full factorial; a list of values or {from, to, num} (evenly spaced)
spec.theta_ext = [0.0, 0.1, 0.2]
spec.ball_distance = { from = 0.15, to = 0.35, num = 5 }

[random]                       # seeded draws: {uniform = [low, high]} or {normal = [mean, sd]}
error.timing = { uniform = [-0.03, 0.03] }
```

Variables (``[grid]`` and ``[random]``): ``spec.<KickSpec field>``; ``robot.rotor_inertia_scale``,
``robot.link_mass_scale``, ``robot.turf_deceleration`` (m/s²), ``robot.restitution``;
``error.ball_x``, ``error.ball_y`` (m), ``error.timing`` (s), ``error.torque_scale``
(:mod:`kickverify.study.perturb` says what each does).

Runs: every grid point × every sample × every kick × every replay mode, one replay each (but a
whole-body kick, ``standing``, is replayed in standing mode only: its runs in the other modes are
not made, as in the report; a sweep with such a kick and no standing mode is an error). Sample
``k`` draws each random variable from its own generator seeded by (seed, k, the variable's name),
so every grid point sees the same draws (common random numbers: differences between grid points
are not sampling noise) and adding a variable changes no other's draws. A run's id is a hash of
everything that defines it (robot, effective spec, robot parameters, errors, kick, mode, seed,
sample): the same file and seed give the same ids, which is how an interrupted sweep resumes.

Nothing in a sweep file is executed: it is data (no expressions, no module names).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import zlib
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from kickverify.io import read_toml
from kickverify.errors import SpecError
from kickverify.spec import KickSpec, load_spec
from kickverify.study.compare import STANDING, check_kicks
from kickverify.study.perturb import ERROR_DEFAULTS, ROBOT_DEFAULTS


SWEEP_KEYS = ("robot", "spec", "kicks", "modes", "samples", "seed", "name")
TABLES = ("sweep", "base", "grid", "random")
SPEC_FIELDS = tuple(f.name for f in fields(KickSpec))
VARIABLES = tuple([f"spec.{f}" for f in SPEC_FIELDS] + [f"robot.{k}" for k in ROBOT_DEFAULTS]
                  + [f"error.{k}" for k in ERROR_DEFAULTS])
POSITIVE = ("robot.rotor_inertia_scale", "robot.link_mass_scale", "robot.turf_deceleration", "error.torque_scale")
DISTRIBUTIONS = ("uniform", "normal")
MAX_RUNS = 1_000_000
WHOLE_BODY = {STANDING: ("standing",)}
"""Kicks planned for the whole robot on its support foot, and the replay modes that can replay them
(study.compare.run_chain: a whole-body plan on one foot replays standing only)."""


@dataclass(frozen=True)
class Run:
    """One replay of one kick: everything that defines it, and its id."""

    run_id: str
    plan_key: str         #: runs with the same plan key share the planned kick
    index: int            #: position in the sweep's order
    point: int            #: grid point
    sample: int
    kick: str
    mode: str
    spec: dict            #: effective KickSpec fields
    robot: dict           #: robot parameters (ROBOT_DEFAULTS keys)
    error: dict           #: execution errors (ERROR_DEFAULTS keys)
    values: dict          #: the swept variables' values ("spec.theta_ext": 0.1, ...)
    invalid: str | None = None  #: why these values are no valid spec (a random draw), if they are not


@dataclass
class Sweep:
    path: Path
    name: str
    robot: str            #: built-in name or absolute path of the robot TOML
    base_spec: KickSpec
    kicks: tuple
    modes: tuple
    samples: int
    seed: int | None
    grid: dict = field(default_factory=dict)     #: variable -> list of values
    random: dict = field(default_factory=dict)   #: variable -> (distribution, a, b)

    @property
    def variables(self) -> list[str]:
        return list(self.grid) + list(self.random)

    def points(self) -> list[dict]:
        names = list(self.grid)
        return [dict(zip(names, combo)) for combo in itertools.product(*(self.grid[n] for n in names))]

    def draws(self, sample: int) -> dict:
        out = {}
        for name, (dist, a, b) in self.random.items():
            rng = np.random.default_rng([int(self.seed), int(sample), zlib.crc32(name.encode())])
            out[name] = float(rng.uniform(a, b) if dist == "uniform" else rng.normal(a, b))
        return out

    def runs(self) -> list[Run]:
        out = []
        points = self.points()
        for p, point in enumerate(points):
            for s in range(self.samples):
                values = dict(point, **self.draws(s))
                try:
                    spec, robot, error = self.resolve(values)
                    invalid = None
                except SpecError as exc:  # a draw the kick cannot use: recorded as that run's error
                    spec, robot, error = self.resolve(values, check=False)
                    invalid = str(exc)
                for kick in self.kicks:
                    # the distance optimum depends on the turf too (its roll-out); the others do not
                    plan_key = _hash(dict(robot=self.robot, spec=spec, kick=kick,
                                          rotor=robot["rotor_inertia_scale"], links=robot["link_mass_scale"],
                                          turf=robot["turf_deceleration"] if kick == "distance" else None))
                    for mode in self.modes_of(kick):
                        rid = _hash(dict(robot=self.robot, spec=spec, params=robot, error=error, kick=kick, mode=mode,
                                         seed=self.seed if self.random else None, sample=s if self.random else None))
                        out.append(Run(run_id=rid, plan_key=plan_key, index=len(out), point=p, sample=s, kick=kick,
                                       mode=mode, spec=spec, robot=robot, error=error, values=values,
                                       invalid=invalid))
        return out

    def modes_of(self, kick: str) -> tuple:
        """The replay modes of ``kick``'s runs: a whole-body kick (:data:`WHOLE_BODY`) replays in
        standing mode only, as in the report; every other kick in every mode of the sweep."""
        return tuple(m for m in self.modes if kick not in WHOLE_BODY or m in WHOLE_BODY[kick])

    def resolve(self, values: dict, check: bool = True) -> tuple[dict, dict, dict]:
        """(effective spec fields, robot parameters, errors) for one set of variable values."""
        spec = self.base_spec.to_dict()
        robot, error = dict(ROBOT_DEFAULTS), dict(ERROR_DEFAULTS)
        for name, v in values.items():
            group, key = name.split(".", 1)
            {"spec": spec, "robot": robot, "error": error}[group][key] = v
        if robot["restitution"] is not None:
            spec["restitution"] = robot["restitution"]
        robot["restitution"] = spec["restitution"]
        if check:
            KickSpec(**spec)  # raises SpecError for a value the kick cannot use
        return spec, robot, error

    def describe(self) -> dict:
        return dict(name=self.name, robot=self.robot, base_spec=self.base_spec.to_dict(), kicks=list(self.kicks),
                    modes=list(self.modes), samples=self.samples, seed=self.seed,
                    grid={k: list(v) for k, v in self.grid.items()},
                    random={k: dict(distribution=d, a=a, b=b) for k, (d, a, b) in self.random.items()})


def _hash(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _flatten(table: dict, prefix: str = "") -> dict:
    """TOML dotted keys (spec.theta_ext = ...) arrive as nested tables; distributions and ranges
    are tables too, told apart by their keys."""
    out = {}
    for k, v in table.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict) and not (set(v) & {"from", "to", "num", *DISTRIBUTIONS}) and v:
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


def _number(path, name, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise SpecError(f"{path}: {name} = {v!r} is not a finite number; give a number in SI units")
    return float(v)


def _check_variable(path, table, name):
    if name not in VARIABLES:
        raise SpecError(f"{path}: [{table}] {name}: unknown field; use spec.<KickSpec field>, "
                        f"robot.{{{','.join(ROBOT_DEFAULTS)}}} or error.{{{','.join(ERROR_DEFAULTS)}}}")


def _grid_values(path, name, v) -> list:
    if isinstance(v, dict):
        extra = set(v) - {"from", "to", "num"}
        if extra or not {"from", "to", "num"} <= set(v):
            raise SpecError(f"{path}: [grid] {name}: give a list of values or {{from, to, num}}")
        lo, hi = _number(path, f"{name}.from", v["from"]), _number(path, f"{name}.to", v["to"])
        num = v["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise SpecError(f"{path}: [grid] {name}: num = {num!r} gives an empty range; give an integer >= 1")
        if lo > hi:
            raise SpecError(f"{path}: [grid] {name}: from {lo:g} > to {hi:g} is an empty range; give from <= to")
        return [float(f"{x:.12g}") for x in np.linspace(lo, hi, num)]  # 0.2, not 0.19999999999999998
    if not isinstance(v, list):
        raise SpecError(f"{path}: [grid] {name} = {v!r}: give a list of values or {{from, to, num}}")
    if not v:
        raise SpecError(f"{path}: [grid] {name} = []: an empty range; give at least one value")
    if name == "spec.on_the_way":
        return [str(x) for x in v]
    return [_number(path, name, x) for x in v]


def _distribution(path, name, v) -> tuple:
    if not isinstance(v, dict) or len(v) != 1 or next(iter(v)) not in DISTRIBUTIONS:
        raise SpecError(f"{path}: [random] {name}: give exactly one of "
                        + ", ".join(f"{{{d} = [a, b]}}" for d in DISTRIBUTIONS))
    dist, args = next(iter(v.items()))
    if not isinstance(args, list) or len(args) != 2:
        raise SpecError(f"{path}: [random] {name}: {dist} takes two numbers [a, b]")
    a, b = (_number(path, f"{name}.{dist}", x) for x in args)
    if dist == "uniform" and not a <= b:
        raise SpecError(f"{path}: [random] {name}: uniform [{a:g}, {b:g}] is an empty range; give low <= high")
    if dist == "normal" and b < 0:
        raise SpecError(f"{path}: [random] {name}: normal sd = {b:g} must not be negative")
    return (dist, a, b)


def load_sweep(path) -> Sweep:
    """Read and check a sweep file; SpecError with one line naming the problem otherwise."""
    path = Path(path)
    data = read_toml(path, SpecError, "sweep")
    for t in data:
        if t not in TABLES:
            raise SpecError(f"{path}: unknown table or field {t!r}; a sweep file has [{'], ['.join(TABLES)}]")
    head = data.get("sweep")
    if not isinstance(head, dict):
        raise SpecError(f"{path}: no [sweep] table; add [sweep] with robot, kicks, modes")
    for k in head:
        if k not in SWEEP_KEYS:
            raise SpecError(f"{path}: [sweep] {k}: unknown field; known: {', '.join(SWEEP_KEYS)}")
    robot = head.get("robot", "op2x")
    if not isinstance(robot, str) or not robot:
        raise SpecError(f"{path}: [sweep] robot = {robot!r}: give a built-in name or a robot TOML path")
    from kickverify.robot.loader import BUILTIN

    if robot not in BUILTIN:
        robot = str((path.parent / robot).resolve())
    base = load_spec((path.parent / head["spec"]) if "spec" in head else None)
    overrides = data.get("base", {})
    if not isinstance(overrides, dict):
        raise SpecError(f"{path}: [base] must be a table of KickSpec fields")
    for k in overrides:
        if k not in SPEC_FIELDS:
            raise SpecError(f"{path}: [base] {k}: unknown field; known: {', '.join(SPEC_FIELDS)}")
    try:
        base = KickSpec(**dict(base.to_dict(), **overrides))
    except SpecError as exc:
        raise SpecError(f"{path}: [base]: {exc}") from None

    def names(key, default):
        v = head.get(key, default)
        if not isinstance(v, list) or not v or not all(isinstance(x, str) for x in v):
            raise SpecError(f"{path}: [sweep] {key} = {v!r}: give a non-empty list of names")
        return v

    try:
        kicks, modes = check_kicks(names("kicks", ["analytic"]), names("modes", ["fixed-trunk"]))
    except SpecError as exc:
        raise SpecError(f"{path}: [sweep] {exc}") from None
    for k in kicks:
        if k in WHOLE_BODY and not set(modes) & set(WHOLE_BODY[k]):
            raise SpecError(f"{path}: [sweep] kick {k!r} is a whole-body plan that replays in "
                            f"{' or '.join(WHOLE_BODY[k])} mode only, and modes = {list(modes)} has none; "
                            f"add {WHOLE_BODY[k][0]!r} to modes")
    samples = head.get("samples", 1)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise SpecError(f"{path}: [sweep] samples = {samples!r}: give an integer >= 1")
    seed = head.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise SpecError(f"{path}: [sweep] seed = {seed!r}: give an integer >= 0")
    grid_t, random_t = data.get("grid", {}), data.get("random", {})
    if not isinstance(grid_t, dict) or not isinstance(random_t, dict):
        raise SpecError(f"{path}: [grid] and [random] must be tables of variables")
    grid = {}
    for name, v in _flatten(grid_t).items():
        _check_variable(path, "grid", name)
        grid[name] = _grid_values(path, name, v)
    rand = {}
    for name, v in _flatten(random_t).items():
        _check_variable(path, "random", name)
        if name in grid:
            raise SpecError(f"{path}: {name} is in both [grid] and [random]; give it in one")
        if name == "spec.on_the_way":
            raise SpecError(f"{path}: [random] spec.on_the_way is not a number; put it in [grid]")
        rand[name] = _distribution(path, name, v)
    if rand and seed is None:
        raise SpecError(f"{path}: [random] has distributions but [sweep] has no seed; add seed = <integer>")
    if samples > 1 and not rand:
        raise SpecError(f"{path}: [sweep] samples = {samples} but nothing is random; add a [random] table or set samples = 1")
    sweep = Sweep(path=path, name=str(head.get("name", path.stem)), robot=robot, base_spec=base, kicks=kicks,
                  modes=modes, samples=samples, seed=seed, grid=grid, random=rand)
    n = len(sweep.points()) * samples * sum(len(sweep.modes_of(k)) for k in kicks)
    if n > MAX_RUNS:
        raise SpecError(f"{path}: {n} runs is more than {MAX_RUNS}; split the sweep")
    for name, values in grid.items():
        if name in POSITIVE and min(values) <= 0:
            raise SpecError(f"{path}: [grid] {name} must be positive")
    for name, (dist, a, b) in rand.items():
        if name in POSITIVE and (dist == "normal" or a <= 0):
            raise SpecError(f"{path}: [random] {name} must stay positive: give uniform [low, high] with low > 0")
    try:  # every grid point must be a valid spec (the random draws are checked per run)
        for point in sweep.points():
            sweep.resolve(point)
    except SpecError as exc:
        raise SpecError(f"{path}: a grid point is not a valid spec: {exc}") from None
    return sweep
