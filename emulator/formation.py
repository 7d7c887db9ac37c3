# SPDX-License-Identifier: GPL-3.0-or-later
"""Formations: the stress matrix, the leaders and their set-points, loaded from TOML and checked.

``load_formation("five")`` reads ``fixtures/formations/five.toml`` and rejects any formation the
checker does not pass (``validate=False`` skips the checker, for the checker's own tests).

Checker conditions (docs/afc_ral.md §1-§3, §6), each reported by name:

* ``symmetry``: Omega = Omega^T.
* ``equilibrium``: Omega [p 1] = 0, i.e. Omega p = 0 and zero row sums.
* ``rank``: rank Omega = N - d - 1.
* ``psd``: Omega is positive semi-definite.
* ``leaders_span``: at least d + 1 leaders whose nominal positions affinely span R^d.
* ``omega_ff_pd``: the follower block Omega_ff is positive definite (then -Omega_ff is Hurwitz and
  the followers' equilibrium -Omega_ff^-1 Omega_fl z_l is unique).
* ``ral_feasible``: for every follower i and every missing neighbour m that is a follower, i can
  infer m (>= d known neighbours whose offsets span R^d with cond(H^T H) <= RAL_COND_MAX), and the
  closed loop with RAL substituted has no unstable eigenvalue.

The RAL geometry lives here because it is the formation's: whether a follower's known neighbours
determine a missing one (:func:`ral_refusal`) and the stress the agents effectively run while it is
missing (:func:`ral_weights`). The checker needs it, and so does the RAL inference of
:mod:`emulator.afc`, which builds on this module.

Tolerance (``DEFAULT_TOL`` = 1e-6, relative to the spectral norm of Omega): a stress solved in
double precision is about 1e-15 off and one stored as float32 (the firmware's table) about 1e-7,
while the thesis's 4-decimal 7-drone weights are 1e-4 off and bias the followers by 5 mm
(docs/afc_ral.md §3). 1e-6 accepts the first two with margin and rejects the rounding. Eigenvalues
below ``tol * |Omega|`` count as zero for ``rank``, ``psd`` and ``omega_ff_pd``.

An agent that keeps exactly d known neighbours when one is missing gets an exact fit and therefore
a command that is identically zero: it freezes where it is. That is a ``RalCase`` with status
"freezes", not a failure: it cannot diverge or collide, and Zhao's 7-agent formation (valid for
AFC) has such agents. A missing LEADER cannot be replaced by RAL at all (the remaining leaders no
longer fix the affine map: a zero eigenvalue); those cases are "leader_unsupported", reported but
not a defect of the formation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import numpy as np
import numpy.typing as npt

from emulator.device import MAX_RADIO_ID, agent_name
from emulator.errors import FixtureError
from emulator.fixture import check_keys, integer, number, read_fixture, text
from emulator.types import FloatArray

DEFAULT_TOL = 1e-6
"""Relative tolerance of the checker (see the module docstring for why)."""
RAL_COND_MAX = 1e3
"""Largest cond(H^T H) at which RAL still inverts. cond(H^T H) = (s_max / s_min)^2 of the nominal
offsets; the error of the inferred position grows with s_max / s_min, which is about 32 here: a
5 cm position error can then become a metre-scale inference error. Every RAL case of the shipped
formations is below 25 (the 5-drone drone 5: 11.4), and the firmware inverts in float32."""
RAL_SPAN_TOL = 1e-6
"""Relative singular value of H below which the known neighbours do not span R^d at all."""

RalReason = Literal["too_few_neighbours", "not_spanning", "singular"]


@dataclass(frozen=True)
class RalRefusal:
    """Why an inference was refused: fewer than d known neighbours, offsets that do not span R^d,
    or an H^T H too ill-conditioned to invert (cond > RAL_COND_MAX)."""

    reason: RalReason


_REQUIRED = ("name", "d", "ids", "leaders", "nominal", "leader_targets", "weights", "altitude", "source")
_OPTIONAL = ("gain", "speed_limit")


class FormationError(ValueError):
    """A Formation built with inconsistent fields; ``field`` names the offending one."""

    def __init__(self, field_name: str, reason: str) -> None:
        super().__init__(f"{field_name}: {reason}")
        self.field = field_name
        self.reason = reason


@dataclass(frozen=True, eq=False)
class Formation:
    """N agents in R^d: radio ids, leader indices, nominal positions, stress matrix and set-points.

    ``leader_targets[k]`` is the set-point of agent ``leaders[k]``. The arrays are copied and made
    read-only. ``altitude`` is the flight altitude (d = 2) and the take-off altitude (both d).
    """

    name: str
    d: int
    ids: tuple[int, ...]
    leaders: tuple[int, ...]
    nominal: FloatArray
    leader_targets: FloatArray
    weights: FloatArray
    altitude: float
    gain: float = 1.0
    speed_limit: float | None = None
    source: str = ""
    _followers: tuple[int, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("nominal", "leader_targets", "weights"):
            array = np.array(getattr(self, name), dtype=np.float64)
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        _check_structure(self)
        leaders = set(self.leaders)
        object.__setattr__(self, "_followers", tuple(i for i in range(len(self.ids)) if i not in leaders))

    @property
    def followers(self) -> tuple[int, ...]:
        """Indices of the agents that are not leaders, ascending."""
        return self._followers

    def index_of(self, radio_id: int) -> int:
        """Index of the agent with this radio id; ValueError if the formation has none."""
        try:
            return self.ids.index(radio_id)
        except ValueError:
            raise ValueError(f"radio id {agent_name(radio_id)} is not in formation {self.name!r}") from None

    def neighbours(self, i: int) -> tuple[int, ...]:
        """The agents j != i with a non-zero stress entry Omega_ij."""
        if not 0 <= i < len(self.ids):
            raise ValueError(f"i: {i} is not an agent index of formation {self.name!r} (N = {len(self.ids)})")
        row = self.weights[i]
        return tuple(j for j in range(len(self.ids)) if j != i and row[j] != 0.0)

    def affine_map(self) -> tuple[FloatArray, FloatArray]:
        """(A, b) with ``leader_targets ~ A p_l + b``, least squares over the leaders.

        Exact when there are d + 1 leaders in general position. ValueError if the leaders' nominal
        positions do not affinely span R^d (the map is then not determined).
        """
        problem = _leader_span_problem(self, DEFAULT_TOL)
        if problem is not None:
            raise ValueError(f"leaders: {problem}; the affine map is not determined")
        lifted = np.hstack([self.nominal[list(self.leaders)], np.ones((len(self.leaders), 1))])
        solution = np.asarray(np.linalg.lstsq(lifted, self.leader_targets, rcond=None)[0], dtype=np.float64)
        matrix: FloatArray = solution[: self.d].T.copy()
        offset: FloatArray = solution[self.d].copy()
        return matrix, offset

    def targets(self) -> FloatArray:
        """N x d end state: the leaders' set-points and the followers' equilibrium
        ``-Omega_ff^-1 Omega_fl z_l``. With leaders at ``A p_l + b`` this is ``A p + b``: the reference
        of the RSE (docs/afc_ral.md §2, §7 bug 14), not the nominal p. ValueError if Omega_ff is not
        positive definite (the followers' end state would depend on where they start)."""
        result = np.zeros((len(self.ids), self.d))
        result[list(self.leaders)] = self.leader_targets
        followers = list(self.followers)
        if followers:
            smallest = _follower_eigenvalues(self)[0]
            if smallest <= DEFAULT_TOL * _scale(self.weights):
                raise ValueError(f"omega_ff: not positive definite (smallest eigenvalue {smallest:.3g}); "
                                 "the followers' end state is not unique")
            coupling = self.weights[np.ix_(followers, list(self.leaders))] @ self.leader_targets
            result[followers] = -np.linalg.solve(self.weights[np.ix_(followers, followers)], coupling)
        return result

    def label(self, i: int) -> str:
        """``"agent 3 (0x20)"``: index and radio id, for messages."""
        return f"agent {i} ({agent_name(self.ids[i])})"


@dataclass(frozen=True)
class Failure:
    """One failed checker condition."""

    condition: str
    message: str


RalStatus = Literal["ok", "freezes", "leader_unsupported", "infeasible"]


@dataclass(frozen=True)
class RalCase:
    """What happens when follower ``agent`` loses neighbour ``missing`` and runs RAL."""

    agent: int
    missing: int
    status: RalStatus
    message: str


# -- RAL geometry ---------------------------------------------------------------------------------

def ral_refusal(formation: Formation, i: int, known: Sequence[int]) -> RalRefusal | None:
    """Whether agent ``i`` can infer a missing neighbour from the ``known`` ones (None = it can)."""
    if len(known) < formation.d:
        return RalRefusal("too_few_neighbours")
    offsets = formation.nominal[i] - formation.nominal[list(known)]
    singular_values = np.linalg.svd(offsets, compute_uv=False)
    if singular_values[-1] <= RAL_SPAN_TOL * singular_values[0]:
        return RalRefusal("not_spanning")
    if (singular_values[0] / singular_values[-1]) ** 2 > RAL_COND_MAX:
        return RalRefusal("singular")
    return None


def ral_coefficients(formation: Formation, i: int, missing: int,
                     known: Sequence[int]) -> FloatArray | RalRefusal:
    """beta with ``z_i - zhat_m = sum_j beta_j (z_i - z_j)`` over ``known`` (in the order given).

    These are the least-squares coefficients of ``p_i - p_m`` on the offsets ``p_i - p_j``: with
    RAL, agent i's law becomes ``sum_j (Omega_ij + Omega_im beta_j)(z_i - z_j)`` (docs/afc_ral.md §6).
    """
    refusal = ral_refusal(formation, i, known)
    if refusal is not None:
        return refusal
    offsets = formation.nominal[i] - formation.nominal[list(known)]
    target = formation.nominal[i] - formation.nominal[missing]
    beta: FloatArray = offsets @ np.linalg.solve(offsets.T @ offsets, target)
    return beta


def ral_weights(formation: Formation, missing: int) -> FloatArray:
    """The stress entries the agents effectively use while ``missing`` is lost and every follower
    next to it runs RAL: row i gets ``Omega_ij + Omega_im beta_j`` on its known neighbours, 0 on the
    missing one; every diagonal is minus the row's off-diagonal sum, since the law never reads the
    diagonal. The followers' closed loop (without the missing one) is then
    ``zdot_F = -gain * W_FF z_F + (leader terms)``.

    ValueError if a follower next to ``missing`` would refuse to infer it.
    """
    weights = formation.weights.copy()
    for i in formation.followers:
        if i == missing or missing not in formation.neighbours(i):
            continue
        known = [j for j in formation.neighbours(i) if j != missing]
        beta = ral_coefficients(formation, i, missing, known)
        if isinstance(beta, RalRefusal):
            raise ValueError(f"agent {i} refuses to infer agent {missing}: {beta.reason}")
        weights[i, known] += weights[i, missing] * beta
        weights[i, missing] = 0.0
    np.fill_diagonal(weights, 0.0)
    np.fill_diagonal(weights, -weights.sum(axis=1))
    return weights


# -- the checker -----------------------------------------------------------------------------------

def check_formation(f: Formation, tol: float = DEFAULT_TOL) -> list[Failure]:
    """Every failed condition of the module docstring; an empty list means the formation is valid."""
    failures: list[Failure] = []
    n, d = len(f.ids), f.d
    scale = _scale(f.weights)
    asymmetry = float(np.abs(f.weights - f.weights.T).max())
    if asymmetry > tol * scale:
        failures.append(Failure("symmetry", f"max |Omega_ij - Omega_ji| = {asymmetry:.3g} > {tol:g} x "
                                "|Omega|"))
    lifted = np.hstack([f.nominal, np.ones((n, 1))])
    residual = float(np.abs(f.weights @ lifted).max())
    if residual > tol * scale * float(np.abs(lifted).max()):
        failures.append(Failure("equilibrium", _equilibrium_message(f, residual, tol)))
    eigenvalues = np.asarray(np.linalg.eigvalsh((f.weights + f.weights.T) / 2.0), dtype=np.float64)
    rank = int(np.count_nonzero(np.abs(eigenvalues) > tol * scale))
    if rank != n - d - 1:
        failures.append(Failure("rank", f"rank {rank} != N - d - 1 = {n - d - 1} (eigenvalues "
                                f"{_values(eigenvalues)}): the stress does not make the framework "
                                "universally rigid"))
    if eigenvalues[0] < -tol * scale:
        failures.append(Failure("psd", f"negative eigenvalue {eigenvalues[0]:.4g} (eigenvalues "
                                f"{_values(eigenvalues)})"))
    span = _leader_span_problem(f, tol)
    if span is not None:
        failures.append(Failure("leaders_span", span))
    if f.followers:
        follower_eigenvalues = _follower_eigenvalues(f)
        if follower_eigenvalues[0] <= tol * scale:
            kind = "singular" if follower_eigenvalues[0] >= -tol * scale else "indefinite"
            failures.append(Failure("omega_ff_pd", f"Omega_ff is {kind}, not positive definite: eigenvalues "
                                    f"{_values(follower_eigenvalues)}; the followers' end state is not "
                                    "unique (it depends on where they start)"))
    infeasible = (case.message for case in ral_cases(f, tol) if case.status == "infeasible")
    failures.extend(Failure("ral_feasible", message) for message in dict.fromkeys(infeasible))
    return failures


def validate_formation(f: Formation, path: str) -> None:
    """Raise one FixtureError naming every failed condition (field = the condition names)."""
    failures = check_formation(f)
    if failures:
        names = ",".join(dict.fromkeys(failure.condition for failure in failures))
        raise FixtureError(path, names, "; ".join(f"{x.condition}: {x.message}" for x in failures))


def ral_cases(f: Formation, tol: float = DEFAULT_TOL) -> tuple[RalCase, ...]:
    """Every (follower, missing neighbour) pair and what RAL does for it (module docstring)."""
    cases: list[RalCase] = []
    for missing in range(len(f.ids)):
        agents = [i for i in f.followers if i != missing and missing in f.neighbours(i)]
        refusals = {i: ral_refusal(f, i, [j for j in f.neighbours(i) if j != missing]) for i in agents}
        loop = None if any(refusals.values()) else _ral_closed_loop(f, missing)
        for i in agents:
            cases.append(_ral_case(f, i, missing, refusals[i], loop, tol))
    return tuple(cases)


def load_formation(name_or_path: str | Path, validate: bool = True) -> Formation:
    """Load ``fixtures/formations/<name>.toml`` (or a path). FixtureError naming file and field for a
    malformed file, and (unless ``validate`` is False) for a formation the checker rejects."""
    path, data = read_fixture("formations", name_or_path)
    check_keys(data, path, "", _REQUIRED, _OPTIONAL)
    d = integer(data["d"], path, "d", 2, 3)
    ids = _integers(data["ids"], path, "ids", MAX_RADIO_ID)
    leaders = _integers(data["leaders"], path, "leaders", len(ids) - 1)
    speed_limit = data.get("speed_limit")
    try:
        formation = Formation(
            name=text(data["name"], path, "name"),
            d=d,
            ids=ids,
            leaders=leaders,
            nominal=_matrix(data["nominal"], path, "nominal", len(ids), d),
            leader_targets=_matrix(data["leader_targets"], path, "leader_targets", len(leaders), d),
            weights=_matrix(data["weights"], path, "weights", len(ids), len(ids)),
            altitude=number(data["altitude"], path, "altitude"),
            gain=number(data.get("gain", 1.0), path, "gain"),
            speed_limit=None if speed_limit is None else number(speed_limit, path, "speed_limit"),
            source=text(data["source"], path, "source"),
        )
    except FormationError as error:
        raise FixtureError(path, error.field, error.reason) from None
    if validate:
        validate_formation(formation, path)
    return formation


def _check_structure(f: Formation) -> None:
    n = len(f.ids)
    if not f.name:
        raise FormationError("name", "must not be empty")
    if f.d not in (2, 3):
        raise FormationError("d", f"must be 2 or 3, got {f.d}")
    if n == 0:
        raise FormationError("ids", "a formation needs at least one agent")
    for k, radio_id in enumerate(f.ids):
        if not 0 <= radio_id <= MAX_RADIO_ID:
            raise FormationError(f"ids[{k}]", f"radio id must be in [0, {MAX_RADIO_ID}], got {radio_id}")
        if radio_id in f.ids[:k]:
            raise FormationError(f"ids[{k}]", f"duplicate radio id {agent_name(radio_id)}")
    for k, leader in enumerate(f.leaders):
        if not 0 <= leader < n:
            raise FormationError(f"leaders[{k}]", f"{leader} is not an agent index (N = {n})")
        if leader in f.leaders[:k]:
            raise FormationError(f"leaders[{k}]", f"duplicate leader {leader}")
    shapes = (("nominal", (n, f.d)), ("leader_targets", (len(f.leaders), f.d)), ("weights", (n, n)))
    for name, shape in shapes:
        array = getattr(f, name)
        if array.shape != shape:
            raise FormationError(name, f"shape must be {shape}, got {array.shape}")
        if not np.isfinite(array).all():
            raise FormationError(name, "all entries must be finite")
    for name, value in (("altitude", f.altitude), ("gain", f.gain), ("speed_limit", f.speed_limit)):
        if value is not None and not (np.isfinite(value) and value > 0.0):
            raise FormationError(name, f"must be a positive finite number, got {value}")


def _integers(value: object, path: str, where: str, high: int) -> tuple[int, ...]:
    if not isinstance(value, list):
        raise FixtureError(path, where, f"must be a list of integers, got {type(value).__name__}")
    return tuple(integer(item, path, f"{where}[{k}]", 0, high) for k, item in enumerate(value))


def _matrix(value: object, path: str, where: str, rows: int, cols: int) -> FloatArray:
    if not isinstance(value, list) or len(value) != rows:
        got = f"{len(value)} rows" if isinstance(value, list) else type(value).__name__
        raise FixtureError(path, where, f"must be a list of {rows} rows of {cols} numbers, got {got}")
    result = np.empty((rows, cols))
    for r, row in enumerate(value):
        if not isinstance(row, list) or len(row) != cols:
            got = f"{len(row)} numbers" if isinstance(row, list) else type(row).__name__
            raise FixtureError(path, f"{where}[{r}]", f"must be a list of {cols} numbers, got {got}")
        for c, item in enumerate(row):
            result[r, c] = number(item, path, f"{where}[{r}][{c}]")
    return result


def _scale(weights: FloatArray) -> float:
    norm = float(np.linalg.norm(weights, 2))
    return norm if norm > 0.0 else 1.0


def _follower_eigenvalues(f: Formation) -> FloatArray:
    block = f.weights[np.ix_(list(f.followers), list(f.followers))]
    eigenvalues = np.asarray(np.linalg.eigvalsh((block + block.T) / 2.0), dtype=np.float64)
    return eigenvalues


def _leader_span_problem(f: Formation, tol: float) -> str | None:
    count = len(f.leaders)
    if count < f.d + 1:
        return (f"{count} leaders < d + 1 = {f.d + 1}: the leaders cannot affinely span R^{f.d}, so "
                "the target formation is not determined")
    offsets = f.nominal[list(f.leaders)] - f.nominal[list(f.leaders)].mean(axis=0)
    singular_values = np.linalg.svd(offsets, compute_uv=False)
    if singular_values[f.d - 1] <= tol * max(float(singular_values[0]), 1.0):
        return (f"the leaders' nominal positions are affinely dependent (singular values "
                f"{_values(singular_values)}): they do not span R^{f.d}")
    return None


def _equilibrium_message(f: Formation, residual: float, tol: float) -> str:
    row_sums = float(np.abs(f.weights.sum(axis=1)).max())
    message = (f"Omega [p 1] != 0: max residual {residual:.3g} (row sums up to {row_sums:.3g}), "
               f"above {tol:g} x |Omega| x max|[p 1]|")
    at_nominal = replace(f, leader_targets=f.nominal[list(f.leaders)])
    try:
        bias = float(np.linalg.norm(at_nominal.targets() - f.nominal, axis=1).max())
    except ValueError:
        return message
    return (f"{message}; with the leaders at their nominal positions the followers settle up to "
            f"{bias * 1e3:.2f} mm away from theirs")


def _ral_closed_loop(f: Formation, missing: int) -> FloatArray:
    """Eigenvalues (real parts, descending) of the followers' closed loop while ``missing`` is lost."""
    remaining = [i for i in f.followers if i != missing]
    if not remaining:
        return np.zeros(0)
    block = ral_weights(f, missing)[np.ix_(remaining, remaining)]
    return np.sort(np.linalg.eigvals(-f.gain * block).real)[::-1]


def _ral_case(f: Formation, i: int, missing: int, refusal: RalRefusal | None, loop: FloatArray | None,
              tol: float) -> RalCase:
    who, lost = f.label(i), f.label(missing)
    if missing in f.leaders:
        eig = "" if loop is None else f" (closed-loop eigenvalues {_values(loop)})"
        return RalCase(i, missing, "leader_unsupported",
                       f"{who} cannot replace missing leader {lost} by RAL: the remaining leaders no longer "
                       f"fix the affine map, so the closed loop keeps a zero eigenvalue{eig}; RAL for "
                       "leaders is unsupported, which is not a defect of the formation")
    known = [j for j in f.neighbours(i) if j != missing]
    if refusal is not None:
        return RalCase(i, missing, "infeasible",
                       f"{who} cannot infer missing {lost} from its known neighbours {known}: "
                       f"{refusal.reason} (needs >= d = {f.d} offsets spanning R^{f.d}, cond(H^T H) <= "
                       f"{RAL_COND_MAX:g})")
    if loop is not None and loop.size and loop[0] > tol * _scale(f.weights):
        return RalCase(i, missing, "infeasible",
                       f"with {lost} missing and RAL running, the followers' closed loop is unstable "
                       f"(eigenvalue real parts {_values(loop)})")
    if len(known) == f.d:
        return RalCase(i, missing, "freezes",
                       f"{who} keeps exactly d = {f.d} known neighbours {known} without {lost}: the fit is "
                       "exact, so its command is identically zero and it holds its position")
    eig = "" if loop is None else f"; closed-loop eigenvalue real parts {_values(loop)}"
    return RalCase(i, missing, "ok", f"{who} infers {lost} from {known}{eig}")


def _values(values: npt.ArrayLike) -> str:
    """``{0, 2}``: 4 significant digits, and rounding noise below 1e-12 shown as 0."""
    return "{" + ", ".join(f"{v if abs(v) > 1e-12 else 0.0:.4g}" for v in np.asarray(values).tolist()) + "}"


__all__ = [
    "DEFAULT_TOL",
    "RAL_COND_MAX",
    "RAL_SPAN_TOL",
    "Failure",
    "Formation",
    "FormationError",
    "RalCase",
    "RalRefusal",
    "check_formation",
    "load_formation",
    "ral_cases",
    "ral_coefficients",
    "ral_refusal",
    "ral_weights",
    "validate_formation",
]
